"""Re-find policy: a track lost inside the view waits for a newcomer born near it to take its ID.

A target the detector keeps missing (an occlusion, a faint stretch) is lost away from the border.
After ``max_lost_s`` its coasting prediction has gone stale, so it leaves the ordinary association,
but for ``max_s`` a new track confirmed within ``max_dist`` of where it was last seen (at its
typical recent size), of its carried prediction, or of where its image velocity at loss carries it
(a target the camera follows moves on in the image, not in the world) takes its ID
(:mod:`perception.tracking.policies.heirs`).
"""

from __future__ import annotations

from perception.tracking.config import RefindConfig
from perception.tracking.state import TrackRecord, xyxy_to_cxcywh


class RefindPolicy:
    """The re-find cue of a track lost in view, and how long it waits."""

    def __init__(self, cfg: RefindConfig, max_lost_s: float) -> None:
        self.cfg = cfg
        self.max_lost_s = max_lost_s

    @property
    def enabled(self) -> bool:
        return self.cfg.max_s > 0

    def on_lost(self, t: TrackRecord) -> None:
        """Note where ``t``, just lost in view, was last seen, at its typical recent size: the last box
        of a fading target is often a sliver of it."""
        if not self.enabled or t.last_det is None:
            return
        cx, cy, w, h = xyxy_to_cxcywh(t.last_det)[0]
        typical = t.memory.typical_size()
        if typical is not None:
            w, h = typical
        t.exit.point = (float(cx), float(cy), float(w), float(h))

    def waiting(self, t: TrackRecord, clock: float) -> bool:
        """Lost in view past ``max_lost_s``: it waits only for an heir, neither matched nor output,
        since seconds of coasting on a stale velocity would sweep it across other targets."""
        return t.exit.in_view and t.lost_for(clock) > self.max_lost_s + 1e-6

    @staticmethod
    def camera_coast(t: TrackRecord, clock: float) -> tuple[float, float]:
        """Where the image velocity of a lost track's last matched detections has carried it by now."""
        t_first, x_first, y_first = t.motion.img_track[0]
        t_last, x_last, y_last = t.motion.img_track[-1]
        span, dt = t_last - t_first, clock - t_last
        if span <= 0:
            return x_last, y_last
        return x_last + (x_last - x_first) / span * dt, y_last + (y_last - y_first) / span * dt
