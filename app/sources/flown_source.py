"""Frames of a simulated scenario flown by the autopilot link (``--source sim:M2 --mavlink URL``).

Frames are rendered when they are due on the host clock, at the scenario's frame rate, from the
attitude and position the MAVLink bridge has just pushed (``sim_fixtures.flown``); a frame that is
late is skipped, as a live camera would drop it, and the scene starts over when it ends
(unless ``loop`` is off). Each item
carries the attitude and position it was rendered with, stamped with the frame's host time, so the
pipeline sees a perfectly aligned camera.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Iterator

from app.errors import InputError
from app.sources.base import SourceItem
from perception.geometry.rotations import R_GIMBAL_FROM_CAM, camera_rotation, matrix_to_euler
from perception.types import Frame


class FlownFrames:
    """Iterates :class:`SourceItem` of ``flown`` (a ``sim_fixtures.flown.FlownScenario``), paced live."""

    def __init__(
        self,
        flown,
        att_buf,
        pos_buf,
        *,
        image_key: str,
        modality: str,
        source_id: str,
        warnings: list[str],
        wait_s: float = 30.0,
        max_age_s: float = 0.2,
        loop: bool = True,
    ) -> None:
        self.flown = flown
        self.att_buf, self.pos_buf = att_buf, pos_buf
        self.image_key, self.modality, self.source_id = image_key, modality, source_id
        self.warnings = warnings
        self.wait_s, self.max_age_s = wait_s, max_age_s
        self.loop = loop
        # (seq, scene index, host time, camera yaw, link's vehicle yaw) per frame, radians
        self.rendered: list[tuple[int, int, float, float, float]] = []
        self.skipped = 0
        self.loops = 0

    def _pose(self, t: float):
        att = self.att_buf.at(t, max_age_s=self.max_age_s)
        pos = self.pos_buf.at(t, max_age_s=2.0)
        return att, pos

    def __iter__(self) -> Iterator[SourceItem]:
        sc = self.flown.scenario
        fps = sc.fps
        deadline = time.monotonic() + self.wait_s
        while True:  # the link first: its attitude and a position fix
            att, pos = self._pose(time.monotonic())
            if att is not None and pos is not None:
                break
            if time.monotonic() > deadline:
                raise InputError(
                    f"no ATTITUDE and GLOBAL_POSITION_INT from the autopilot link within {self.wait_s:g} s: "
                    "the simulated camera is flown by the link (see docs/SITL.md)"
                )
            time.sleep(0.01)
        t0 = time.monotonic()
        seq = 0
        last_index = -1
        while True:
            now = time.monotonic()
            index = int((now - t0) * fps)
            if index >= sc.num_frames:
                if not self.loop:
                    return
                t0 += sc.num_frames / fps  # a live camera does not end: the scene starts over
                last_index = -1
                self.loops += 1
                continue
            if index == last_index:
                time.sleep(max(0.0, t0 + (index + 1) / fps - now))
                continue
            if last_index >= 0 and index > last_index + 1:
                self.skipped += index - last_index - 1
            last_index = index
            att, pos = self._pose(now)
            if att is None or pos is None:
                if not any("link stopped" in w for w in self.warnings):
                    self.warnings.append(
                        f"frame {seq}: the autopilot link stopped sending attitude/position; the simulated "
                        "camera holds still until it returns"
                    )
                time.sleep(0.01)
                last_index -= 1  # render this frame once the link is back
                continue
            cam_att = self.flown.camera_attitude(att, index / fps)
            f = self.flown.render(index, cam_att, pos, (self.image_key,))
            frame = Frame(
                image=f.images[self.image_key],
                timestamp=now,
                seq=seq,
                modality=self.modality,
                intrinsics=sc.intrinsics,
                source_id=self.source_id,
            )
            yaw = matrix_to_euler(camera_rotation(cam_att) @ R_GIMBAL_FROM_CAM.T)[2]
            self.rendered.append((seq, index, now, yaw, att.yaw))
            # Ground truth numbered by the frames the run sees (the scene index skips late frames).
            gt = [dataclasses.replace(g, frame=seq) for g in f.gt]
            yield SourceItem(frame=frame, attitude=cam_att, position=pos, gt=gt)
            seq += 1
