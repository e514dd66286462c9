"""Ground-truth boxes enclose the rendered target pixels and shrink to the visible part under occlusion."""

from __future__ import annotations

import math

import numpy as np
import pytest

from perception.geometry.rotations import R_GIMBAL_FROM_CAM, euler_to_matrix
from perception.types import CameraIntrinsics
from sim_fixtures.raster import OCCLUDER_ID, Camera
from sim_fixtures.render import Scene, Target
from sim_fixtures.scenario import get_scenario
from sim_fixtures.sensor import Degradations
from sim_fixtures.shapes import TargetModel, building_prims
from sim_fixtures.suite import make_background
from sim_fixtures.trajectories import Static

CLEAN = Degradations(noise_sigma=0.0)


def _target_pixels(sc, index):
    """Pixels where the frame differs from the same frame rendered without targets."""
    cam = sc.camera_at(index / sc.fps)
    scene = sc.spec.scene
    full, _, gt = scene.render(cam, index / sc.fps, index)
    empty = Scene(scene.background, scene.lighting, scene.occluders, [])
    bg, _, _ = empty.render(cam, index / sc.fps, index)
    diff = np.abs(full[..., :3].astype(int) - bg[..., :3].astype(int)).max(axis=2)
    return diff, gt


@pytest.mark.parametrize("name", ["S4", "M5"])
def test_gt_boxes_enclose_rendered_target_pixels(name):
    sc = get_scenario(name, seed=2, width=240, height=200, duration_s=3.0, degradations=CLEAN)
    seen = 0
    for index in (0, 30, 60, 89):
        diff, gt = _target_pixels(sc, index)
        changed = diff > 2
        inside = np.zeros_like(changed)
        for g in gt:
            x1, y1, x2, y2 = (int(v) for v in g.box)
            assert 0 <= x1 < x2 <= 240 and 0 <= y1 < y2 <= 200
            # Each box is tight: its border rows/columns contain target pixels.
            box = changed[y1:y2, x1:x2]
            assert box.any(axis=0)[0] and box.any(axis=0)[-1] and box.any(axis=1)[0] and box.any(axis=1)[-1]
            inside[max(0, y1 - 1) : y2 + 1, max(0, x1 - 1) : x2 + 1] = True
            assert g.class_name == "drone" and 4.0 <= g.distance_m <= 60.0
            seen += 1
        # Every pixel the targets changed lies in some GT box (1 px anti-aliasing margin).
        assert not (changed & ~inside).any()
    assert seen >= 4


def _occlusion_scene(wall_offset_m: float):
    rng = np.random.default_rng(0)
    bg, light = make_background(rng, ground=False)
    intr = CameraIntrinsics.from_hfov(200, 200, 0.6)
    R = euler_to_matrix(0.0, 0.0, 0.0) @ R_GIMBAL_FROM_CAM
    cam = Camera(intr.K, R, np.array([0.0, 0.0, -50.0]), 200, 200)
    model = TargetModel("drone", 0.8, (40, 40, 40), variant=0, phase=0.3, rate_hz=8.0)
    target = Target(1, model, Static(np.array([30.0, 0.0, -50.0])))
    # A wall 15 m in front of the camera, its right edge at ``wall_offset_m`` east of the line of sight.
    wall = building_prims(
        np.array([15.0, wall_offset_m - 5.0, 0.0]), (0.5, 10.0, 60.0), 0.0, rng, OCCLUDER_ID
    )
    return Scene(bg, light, wall, [target]), cam


def test_gt_box_shrinks_to_visible_part_under_occlusion():
    free_scene, cam = _occlusion_scene(-20.0)  # wall far to the left: not in front of the drone
    _, _, gt_free = free_scene.render(cam, 0.0)
    half_scene, _ = _occlusion_scene(0.0)  # wall covers the left half of the drone
    _, ids, gt_half = half_scene.render(cam, 0.0)
    full_scene, _ = _occlusion_scene(6.0)  # wall covers it all
    _, _, gt_full = full_scene.render(cam, 0.0)
    assert len(gt_free) == 1 and gt_free[0].visibility == 1.0
    assert len(gt_half) == 1 and len(gt_full) == 0
    f, h = gt_free[0].box, gt_half[0].box
    assert math.isclose(h[2], f[2], abs_tol=1.0)  # right edge unchanged
    assert h[0] > f[0] + 3  # left edge moved right: the box covers only the visible part
    assert 0.2 < gt_half[0].visibility < 0.8
    # The box is exactly the extent of the drone's visible pixels in the id buffer.
    ys, xs = np.nonzero(ids == 1)
    assert (xs.min(), ys.min(), xs.max() + 1, ys.max() + 1) == tuple(int(v) for v in h)


def test_tiny_far_targets_still_have_pixels_and_a_box():
    sc = get_scenario("X2", seed=0, width=360, height=360, duration_s=2.0, degradations=CLEAN)
    f = sc.render_frame(30)
    liner = [g for g in f.gt if g.track_id == 21]
    assert liner and liner[0].class_name == "airplane" and liner[0].distance_m > 3000
    x1, y1, x2, y2 = liner[0].box
    assert 1 <= x2 - x1 <= 8 and 1 <= y2 - y1 <= 8


def test_thermal_and_pseudo_ir_show_targets_hot_on_the_sky():
    from sim_fixtures.sensor import ThermalSensor, pseudo_ir

    scene, cam = _occlusion_scene(-20.0)
    buf, _, gt = scene.render(cam, 0.0)
    x1, y1, x2, y2 = (int(v) for v in gt[0].box)
    th = ThermalSensor(200, 200, seed=0, noise=1.0).render(buf[..., 3].copy(), np.random.default_rng(0))
    pir = pseudo_ir(np.ascontiguousarray(buf[..., :3]))
    for img in (th, pir):
        grey = img[..., 0].astype(float)
        target = grey[y1:y2, x1:x2].max()
        ring = np.concatenate([grey[y1 - 8 : y1 - 4, x1:x2].ravel(), grey[y2 + 4 : y2 + 8, x1:x2].ravel()])
        assert target > ring.mean() + 40
