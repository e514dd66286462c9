"""The tracker's per-frame shortcuts give exactly what the plain formulas give.

Each shortcut (block inverse, fused cost, sorted size histories, batched appearance memory) is
compared with the textbook computation it replaces, on random inputs, to the bit where the
arithmetic is the same and to rounding where it is not; a scripted scene then checks that twenty
targets under a panning camera keep their IDs with every shortcut in the loop.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from perception.tracking import ByteTracker
from perception.tracking.config import MemoryConfig
from perception.tracking.costs import (
    association_cost,
    iou_distance_cost,
    iou_matrix,
    linear_assignment,
    normalised_centre_distance,
)
from perception.tracking.kalman import BoxKalman, _inv2, _inv_spd4
from perception.tracking.policies.memory import MemoryPolicy, _still_box
from perception.tracking.state import (
    Memory,
    TrackRecord,
    cut_by_border,
    means_to_xyxy,
    valid_boxes,
    xyxy_to_cxcywh,
)
from perception.types import Detection, Homography, TrackState


def _boxes(rng, n):
    b = rng.uniform(0, 600, (n, 4))
    b[:, 2:] = b[:, :2] + rng.uniform(0.5, 40, (n, 2))
    return b


def _states(rng, n, warp=True):
    """Kalman states after a few steps, with (warp) or without the camera's coupling of x and y."""
    kf = BoxKalman()
    mean, cov = kf.initiate(xyxy_to_cxcywh(_boxes(rng, n)))
    h = np.array([[1.01, -0.03, 4.0], [0.02, 0.99, -2.0], [2e-5, -1e-5, 1.0]])
    for _ in range(4):
        mean, cov = kf.predict(mean, cov, 1 / 30)
        if warp:
            mean, cov = kf.warp(mean, cov, h)
        mean, cov = kf.update(mean, cov, mean[:, :4] + rng.normal(0, 1, (n, 4)))
    return kf, mean, cov


def _schur_inverse(s):
    """The general 2x2-block (Schur complement) inverse, for any symmetric 4x4."""
    a, b, d = s[:, :2, :2], s[:, :2, 2:], s[:, 2:, 2:]
    ai = np.linalg.inv(a)
    si = np.linalg.inv(d - b.transpose(0, 2, 1) @ ai @ b)
    tr = -ai @ b @ si
    return np.block([[ai - tr @ b.transpose(0, 2, 1) @ ai, tr], [tr.transpose(0, 2, 1), si]])


@pytest.mark.parametrize("warp", [False, True])
def test_block_inverse_equals_the_matrix_inverse(warp):
    rng = np.random.default_rng(1)
    _, _, cov = _states(rng, 12, warp)
    s = cov[:, :4, :4] + np.eye(4) * 2.0
    # The filter never couples the centre with the size: the block-diagonal shortcut applies.
    assert not s[:, :2, 2:].any()
    np.testing.assert_allclose(_inv_spd4(s), np.linalg.inv(s), rtol=1e-12, atol=1e-15)
    # A coupled matrix takes the general path.
    m = rng.normal(0, 1, (12, 4, 4))
    coupled = m @ m.transpose(0, 2, 1) + np.eye(4)
    np.testing.assert_allclose(_inv_spd4(coupled), np.linalg.inv(coupled), rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(_inv_spd4(coupled), _schur_inverse(coupled), rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("warp", [False, True])
def test_block_inverse_equals_the_two_2x2_inverses_to_the_bit(warp):
    rng = np.random.default_rng(11)
    _, _, cov = _states(rng, 9, warp)
    s = cov[:, :4, :4] + np.eye(4) * 2.0
    expect = np.zeros_like(s)
    expect[:, :2, :2], expect[:, 2:, 2:] = _inv2(s[:, :2, :2]), _inv2(s[:, 2:, 2:])
    np.testing.assert_array_equal(_inv_spd4(s), expect)


def test_box_conversions_equal_the_column_formulas_to_the_bit():
    rng = np.random.default_rng(12)
    b = _boxes(rng, 17)
    expect = np.concatenate([(b[:, :2] + b[:, 2:]) / 2, b[:, 2:] - b[:, :2]], axis=1)
    np.testing.assert_array_equal(xyxy_to_cxcywh(b), expect)
    np.testing.assert_array_equal(xyxy_to_cxcywh(b[0]), expect[:1])
    means = np.concatenate([expect, rng.normal(0, 3, (17, 4))], axis=1)
    means[0, 2] = 0.3  # under the 1 px floor
    half = np.maximum(means[:, 2:4], 1.0) / 2
    box = np.concatenate([means[:, :2] - half, means[:, :2] + half], axis=1)
    np.testing.assert_array_equal(means_to_xyxy(means), box)


def test_valid_box_shortcut_equals_the_box_by_box_test():
    rng = np.random.default_rng(13)
    good = _boxes(rng, 12)
    assert valid_boxes(good) is None  # every box valid: no mask needed
    for bad in ([np.nan, 0, 0, 0], [0, 0, np.inf, 5], [-np.inf, 0, 3, 5], [5, 0, 5, 4], [6, 0, 5, 4]):
        b = good.copy()
        b[3] = bad
        expect = np.isfinite(b).all(axis=1) & (b[:, 2:] > b[:, :2]).all(axis=1)
        np.testing.assert_array_equal(valid_boxes(b), expect)
        assert not expect[3] and expect.sum() == 11


def test_look_shortcut_equals_the_border_test():
    policy, size = MemoryPolicy(MemoryConfig()), (640, 512)
    rng = np.random.default_rng(14)
    for case in range(6):
        b = _boxes(rng, 8) * [0.8, 0.6, 0.8, 0.6] + 40  # well inside the frame
        if case == 1:
            b[2] = [0.5, 100, 12, 110]  # cut by the left border
        elif case == 2:
            b[5, 1] = np.nan  # a NaN corner takes the box-by-box test
        elif case == 3:
            b[4] = [600, 500, 639.9, 511.9]  # cut by the right and bottom borders
        dets = [Detection(box, 0.9, embedding=np.full(3, k, dtype=float)) for k, box in enumerate(b)]
        cut = cut_by_border(b, size, policy.cfg.appearance_border_px).any(axis=1)
        looks = policy.looks(dets, b, size)
        assert [look is None for look in looks] == cut.tolist()
        assert cut.any() == (case in (1, 3))
        assert all(look is d.embedding for look, d in zip(looks, dets, strict=True) if look is not None)


def test_batched_predict_and_update_equal_the_per_track_matrix_form():
    rng = np.random.default_rng(2)
    kf, mean, cov = _states(rng, 7)
    dt = 1 / 24
    pm, pc = kf.predict(mean, cov, dt)
    z = pm[:, :4] + rng.normal(0, 1, (7, 4))
    um, uc = kf.update(pm, pc, z)
    f, hm = kf.transition(dt), np.eye(4, 8)
    q, r = kf.process_noise(mean, dt), kf.measurement_noise(z)
    for i in range(7):
        x, p = f @ mean[i], f @ cov[i] @ f.T + q[i]
        np.testing.assert_array_equal(pm[i], x)  # the same products as the batch: to the bit
        np.testing.assert_array_equal(pc[i], p)
        k = p @ hm.T @ np.linalg.inv(hm @ p @ hm.T + r[i])
        x, p = x + k @ (z[i] - hm @ x), (np.eye(8) - k @ hm) @ p
        np.testing.assert_allclose(um[i], x, rtol=1e-10, atol=1e-9)
        np.testing.assert_allclose(uc[i], 0.5 * (p + p.T), rtol=1e-8, atol=1e-8)


def test_warp_equals_the_per_track_jacobian_form():
    rng = np.random.default_rng(3)
    kf, mean, cov = _states(rng, 6)
    h = np.array([[0.98, 0.05, -7.0], [-0.04, 1.03, 3.0], [3e-5, 1e-5, 1.0]])
    wm, wc = kf.warp(mean, cov, h)
    for i in range(6):
        cx, cy = mean[i, :2]
        u, v, w = h @ [cx, cy, 1.0]
        jac = (h[:2, :2] * w - np.outer([u, v], h[2, :2])) / w**2
        sx, sy = np.linalg.norm(jac, axis=0)
        a = np.zeros((8, 8))
        a[0:2, 0:2] = a[4:6, 4:6] = jac
        a[[2, 3, 6, 7], [2, 3, 6, 7]] = [sx, sy, sx, sy]
        expect = a @ mean[i]
        expect[:2] = u / w, v / w
        np.testing.assert_allclose(wm[i], expect, rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(wc[i], a @ cov[i] @ a.T, rtol=1e-10, atol=1e-9)


@pytest.mark.parametrize("shape", [(1, 1), (20, 20), (40, 20), (3, 7), (0, 4), (4, 0)])
def test_fused_cost_equals_iou_and_distance_to_the_bit(shape):
    rng = np.random.default_rng(4)
    a, b = _boxes(rng, shape[0]), _boxes(rng, shape[1])
    if len(a) and len(b):
        b[0] = a[0] + 0.5  # one overlapping pair
    for floor in (rng.uniform(8, 40, len(a)), 24.0):
        distance = np.minimum(normalised_centre_distance(a, b, floor), 1.0)
        expect = 0.5 * (1.0 - iou_matrix(a, b)) + 0.5 * distance
        got = iou_distance_cost(a, b, floor)
        assert got.shape == expect.shape
        np.testing.assert_array_equal(got, expect)
        np.testing.assert_array_equal(association_cost(a, b, "iou+distance", floor), got)


def _best_value(cost, thresh):
    """Largest sum of (thresh - cost) over pairs at cost <= thresh, by brute force."""
    n, m = cost.shape
    best = 0.0
    for k in range(1, min(n, m) + 1):
        for rows in itertools.combinations(range(n), k):
            for cols in itertools.permutations(range(m), k):
                c = cost[list(rows), list(cols)]
                if np.all(c <= thresh):
                    best = max(best, float(np.sum(thresh - c)))
    return best


def test_assignment_shortcuts_keep_the_optimal_matching():
    rng = np.random.default_rng(5)
    for _ in range(300):
        n, m = rng.integers(1, 4, 2)
        cost = rng.uniform(0, 1.3, (n, m))
        matches, free_r, free_c = linear_assignment(cost, 0.8)
        value = sum(0.8 - cost[r, c] for r, c in matches)
        assert value == pytest.approx(_best_value(cost, 0.8), abs=1e-12)
        assert sorted(free_r + [r for r, _ in matches]) == list(range(n))
        assert sorted(free_c + [c for _, c in matches]) == list(range(m))


def test_sorted_size_history_gives_the_median_of_the_last_fifteen():
    rng = np.random.default_rng(6)
    mem = Memory()
    ws, hs = [], []
    for k in range(60):
        w, h = float(rng.choice([5.0, 7.5, 9.0]) + rng.integers(0, 3)), float(rng.uniform(2, 30))
        mem.add_size(w, h)
        ws, hs = (ws + [w])[-15:], (hs + [h])[-15:]
        assert mem.typical_size() == (float(np.median(ws)), float(np.median(hs)))
        if k >= 2:
            assert mem.wh == (float(np.median(ws)), float(np.median(hs)))
        else:
            assert np.isnan(mem.wh[0])


def test_batched_appearance_memory_equals_one_at_a_time():
    rng = np.random.default_rng(7)
    batched, single = [Memory() for _ in range(9)], [Memory() for _ in range(9)]
    for step in range(12):
        # Some memories see nothing this frame, some their first look.
        who = [k for k in range(9) if rng.random() < 0.7 or step > 8]
        looks = [rng.normal(0, 0.3, 3).astype(np.float32) for _ in who]
        Memory.add_appearances([batched[k] for k in who], looks)
        for k, look in zip(who, looks, strict=True):
            single[k].add_appearance(look)
    for b, s in zip(batched, single, strict=True):
        assert b.appearance_n == s.appearance_n
        np.testing.assert_array_equal(b.appearance, s.appearance)
        np.testing.assert_array_equal(b.appearance_var, s.appearance_var)
        assert b.appearance_spread() == s.appearance_spread() or np.isnan(s.appearance_spread())


def test_still_box_equals_the_kalman_box_formula_to_the_bit():
    rng = np.random.default_rng(18)
    for _ in range(500):
        t = TrackRecord(1, TrackState.LOST, 0.9)
        seen = tuple(rng.uniform(-50, 700, 2).tolist())
        mean = np.concatenate([rng.uniform(0, 600, 2), rng.choice([0.2, 1.0, 7.3, np.nan], 2), np.zeros(4)])
        if rng.random() < 0.5:
            for _ in range(3):
                t.memory.add_size(*rng.uniform(0.1, 40, 2).tolist())
            wh = np.array(t.memory.wh)
            got = _still_box(seen, None, t)
        else:
            wh = mean[2:4]
            got = _still_box(seen, mean, t)
        want = means_to_xyxy(np.concatenate([seen, wh])[None])[0]
        assert (
            np.array_equal(got, want, equal_nan=True)
            and got.tobytes() == np.ascontiguousarray(want).tobytes()
        )


def test_box_conversions_round_trip():
    rng = np.random.default_rng(8)
    b = _boxes(rng, 10)
    c = xyxy_to_cxcywh(b)
    np.testing.assert_allclose(c[:, 2:], b[:, 2:] - b[:, :2])
    np.testing.assert_allclose(means_to_xyxy(np.concatenate([c, np.zeros((10, 4))], axis=1)), b, atol=1e-9)
    assert means_to_xyxy(np.zeros((0, 8))).shape == (0, 4)


def test_twenty_targets_keep_their_ids_through_a_pan_with_their_looks():
    """Twenty drones fly across a 640x512 view while the camera pans 1.5 px a frame; the tracker is
    given the homography, the frame size and each detection's look, as the pipeline gives them."""
    rng = np.random.default_rng(9)
    n, frames = 20, 60
    pos = np.column_stack([np.linspace(160, 560, n), rng.uniform(60, 420, n)])
    vel = rng.uniform(-1, 1, (n, 2))
    size = rng.uniform(8, 16, n)
    looks = rng.normal(0, 0.3, (n, 3)).astype(np.float32)
    pan = np.array([[1.0, 0.0, -1.5], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    tracker = ByteTracker()
    ids: dict[int, set[int]] = {k: set() for k in range(n)}
    for f in range(frames):
        pos += vel
        pos[:, 0] -= 1.5 if f else 0.0  # the world seen by a camera panning right
        dets = []
        for k in range(n):
            box = np.array([*pos[k], *(pos[k] + size[k])]) + rng.normal(0, 0.5, 4)
            dets.append(Detection(box, float(rng.uniform(0.65, 0.95)), embedding=looks[k].copy()))
        out = tracker.update(dets, Homography(pan, "imu") if f else None, f / 30, (640, 512))
        for t in out:
            # The reported box is the detection it matched: which target it is follows from it.
            k = int(np.argmin(np.abs(np.array([d.box[0] for d in dets]) - t.box[0])))
            ids[k].add(t.track_id)
            if f >= 20:  # the Kalman velocity is the target's own, the pan taken out (px/s)
                assert t.velocity[0] == pytest.approx(30 * vel[k, 0], abs=10.0)
    assert all(len(v) == 1 for v in ids.values()), ids
    assert len({next(iter(v)) for v in ids.values()}) == n


def test_output_tracks_carry_every_field_and_the_classifiers_labels():
    """The core builds Track positionally (cheaper per track): each field lands where it belongs."""
    from dataclasses import fields

    from perception.types import Track

    names = [f.name for f in fields(Track)][:12]
    assert names == [
        "track_id",
        "box",
        "score",
        "state",
        "label",
        "label_confidence",
        "class_scores",
        "class_locked",
        "age",
        "hits",
        "time_since_update",
        "velocity",
    ]
    tracker = ByteTracker()
    box = np.array([100.0, 100.0, 110.0, 106.0])
    out = []
    for f in range(6):
        out = tracker.update([Detection(box + [2.0 * f, 0, 2.0 * f, 0], 0.9)], None, f / 30, (640, 512))
        if f == 3:
            out[0].label, out[0].label_confidence, out[0].class_locked = "drone", 0.7, True
            out[0].class_scores["drone"] = 0.7
    t = out[0]
    assert (t.track_id, t.state.name, t.hits, t.age, t.time_since_update) == (1, "CONFIRMED", 6, 5, 0)
    np.testing.assert_array_equal(t.box, box + [10.0, 0, 10.0, 0])
    assert t.score == 0.9 and t.velocity[0] == pytest.approx(60.0, abs=15.0)
    assert (t.label, t.label_confidence, t.class_locked) == ("drone", 0.7, True)
    assert t.class_scores == {"drone": 0.7}
    prev_scores = t.class_scores  # carried over as a copy: next frame's dict is a fresh one
    again = tracker.update([Detection(box + [12.0, 0, 12.0, 0], 0.9)], None, 6 / 30, (640, 512))[0]
    assert again.class_scores == prev_scores and again.class_scores is not prev_scores
