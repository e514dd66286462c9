"""bench.trackers: the peers' coordinate adapters and our tracker on a synthetic recording."""

import numpy as np
import pytest

from bench import trackers as bt
from bench.tracker_replay import Recording
from evaluation import EvalBox, Sequence
from perception.tracking import TrackerConfig
from perception.tracking.synthetic import pan_scenario
from perception.types import Homography


def test_reference_coordinates_undo_the_camera_motion():
    ref = bt._Reference()
    shift = Homography(np.array([[1.0, 0, 5.0], [0, 1.0, -3.0], [0, 0, 1.0]]))
    box = np.array([[100.0, 100.0, 110.0, 108.0]])
    for _ in range(4):
        ref.step(shift)
    # A box that moved with the camera sits still in the first frame's coordinates ...
    np.testing.assert_allclose(ref.to_ref(box + [20, -12, 20, -12]), box, atol=1e-9)
    # ... and maps back exactly.
    np.testing.assert_allclose(ref.to_current(ref.to_ref(box)), box, atol=1e-9)
    motion = bt._NorfairMotion(ref.m)
    np.testing.assert_allclose(motion.rel_to_abs(motion.abs_to_rel(box.reshape(2, 2))), box.reshape(2, 2))


def _pan_recording() -> Recording:
    _, frames = pan_scenario(duration_s=3.0, yaw_rate_deg_s=30.0)
    inputs = [(f.detections, f.homography, f.timestamp, (360, 360)) for f in frames]
    gt = [
        EvalBox(frame=k, track_id=1, box=tuple(float(v) for v in f.detections[0].box), score=1.0)
        for k, f in enumerate(frames)
        if f.detections
    ]
    seq = Sequence("pan", gt, num_frames=len(frames), meta={"camera": "Moving"})
    pred = Sequence("pan", [], num_frames=len(frames))
    return Recording("pan", inputs, seq, None, pred, {"fps": 15.0, "tracker": TrackerConfig().model_dump()})


def test_ours_keeps_one_id_through_the_pan_and_the_table_has_every_column():
    rec = _pan_recording()
    assert bt.group_of(rec) == "moving"
    ((name, hota, assa, idf1, idsw, false, ms),) = bt.compare({"pan": rec}, TrackerConfig(), [], 15.0)
    assert name == "ours" and idsw == 0 and assa > 80 and hota > 60 and false == 0 and ms > 0
    assert "| ours |" in bt._table([[name, hota, assa, idf1, idsw, false, ms]])


def test_false_ids_count_the_reported_ids_that_never_overlap_a_true_object():
    gt = Sequence("s", [EvalBox(frame=k, track_id=7, box=(10.0, 10.0, 30.0, 30.0)) for k in range(5)], 5)
    pred = Sequence(
        "s",
        [EvalBox(frame=k, track_id=1, box=(11.0, 10.0, 31.0, 30.0)) for k in range(5)]  # the target
        + [EvalBox(frame=1, track_id=2, box=(100.0, 100.0, 120.0, 120.0))]  # a one-frame false track
        + [EvalBox(frame=k, track_id=3, box=(20.0, 20.0, 40.0, 40.0)) for k in range(5)]  # IoU 0.14
        # a track that once overlapped the target well is not false, however poor elsewhere
        + [EvalBox(frame=0, track_id=4, box=(10.0, 10.0, 30.0, 31.0))]
        + [EvalBox(frame=k, track_id=4, box=(200.0, 0.0, 220.0, 20.0)) for k in range(1, 5)],
        5,
    )
    assert bt.false_ids(gt, pred) == 2


def test_an_unknown_peer_is_a_one_line_error(capsys, tmp_path):
    assert bt.main([str(tmp_path / "x.pkl"), "--peers", "nosuch"]) == 1
    assert "unknown peer" in capsys.readouterr().err


@pytest.mark.parametrize("name", list(bt.PEERS))
def test_every_peer_names_its_package(name):
    assert name.split()[0].split("+")[0] in ("trackers", "boxmot", "norfair")
