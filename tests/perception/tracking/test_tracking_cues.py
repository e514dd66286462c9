from perception.tracking import ByteTracker, TrackerConfig
from perception.tracking.synthetic import count_id_switches, small_target_scenario


def _stats(cost, seed):
    frames = small_target_scenario(n_targets=8, num_frames=200, speed_px_s=60.0, seed=seed)
    tracker = ByteTracker(TrackerConfig(cost=cost))
    return count_id_switches(frames, [tracker.update(f.detections, None, f.timestamp) for f in frames])


def _sum(cost):
    runs = [_stats(cost, seed) for seed in (0, 1, 2)]
    return [sum(getattr(r, k) for r in runs) for k in ("id_switches", "distinct_ids", "matched")]


def test_centre_distance_cue_helps_small_targets():
    iou_sw, iou_ids, iou_matched = _sum("iou")
    d_sw, d_ids, d_matched = _sum("iou+distance")
    # IoU alone loses 3-8 px targets moving ~4 px/frame (tracked in < 30 % of target-frames) ...
    assert iou_matched < 0.3 * 3 * 1600
    # ... the distance cue keeps them (> 80 %) with fewer switches and fewer fragments.
    assert d_matched > 0.8 * 3 * 1600
    assert d_sw < iou_sw and d_ids < iou_ids
    assert d_sw / d_matched < 0.2 * iou_sw / iou_matched
