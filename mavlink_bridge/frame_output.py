"""What each frame's output becomes on the wire, and the output's own timers.

Per frame: CAMERA_TRACKING_IMAGE_STATUS for the primary target (once more when it is lost),
OBSTACLE_DISTANCE_3D and ADSB_VEHICLE for the confirmed targets with a believable range (each
withheld target counted by reason), a STATUSTEXT for each new drone track (rate-limited; the
suppressed ones are counted into the next). Between frames: an idle tracking status, the
NAMED_VALUE_FLOAT health values (EIS_FPS, EIS_NTRK, EIS_LATMS) and the obstacle keepalive.
"""

from __future__ import annotations

import collections
import math
from collections.abc import Callable

from mavlink_bridge.camera import CameraInfo
from mavlink_bridge.config import MavlinkConfig
from mavlink_bridge.link_state import Outbox
from mavlink_bridge.mav import mavlink2 as M
from mavlink_bridge.obstacles import ObstacleOutput
from mavlink_bridge.skip_reasons import RANGE_TOO_UNCERTAIN, SkipCounter
from mavlink_bridge.targets import (
    FrameSnapshot,
    PrimarySelector,
    TargetInfo,
    adsb_fields,
    adsb_skip_reason,
    tracking_image_status_fields,
)
from perception.geometry.range_mixture import range_too_uncertain

_MAX_ANNOUNCED = 1000  # track ids remembered as announced
_MAX_TRACKED_IDS = 4096  # per-track tables are pruned to the live tracks beyond this
_MIN_VELOCITY_DT_S = 0.2  # geolocated positions this far apart give a velocity


class FrameOutput:
    """Sends one frame's messages as our two components through ``outbox``."""

    def __init__(
        self,
        cfg: MavlinkConfig,
        selector: PrimarySelector,
        camera: CameraInfo,
        obstacles: ObstacleOutput,
        adsb_skipped: SkipCounter,
        outbox: Outbox,
        counters: collections.Counter[str],
        uptime_ms: Callable[[], int],
    ) -> None:
        self.cfg = cfg
        self.selector = selector
        self.camera = camera
        self.obstacles = obstacles
        self.adsb_skipped = adsb_skipped  # confirmed targets withheld from ADSB_VEHICLE, by reason
        self.outbox = outbox
        self.counters = counters
        self._uptime_ms = uptime_ms
        self.simulated = False  # sets ADSB_FLAGS_SIMULATED
        self._tracking_active = False
        self._next_idle = 0.0  # next idle CAMERA_TRACKING_IMAGE_STATUS
        self._next_named = 0.0  # next NAMED_VALUE_FLOAT set
        self._adsb_last: dict[int, float] = {}
        self._geo_hist: dict[int, tuple[float, float, float, float]] = {}
        self._vel_cache: dict[int, tuple[float, float, float]] = {}
        self._announced: collections.OrderedDict[int, None] = collections.OrderedDict()
        self._statustext_suppressed = 0
        self._last_statustext = -math.inf
        self._fps_ema: float | None = None
        self._last_write_t: float | None = None
        self._last_latency_ms: float | None = None
        self._last_ntracks = 0

    # ----------------------------------------------------------------- timers
    def tracking_changed(self) -> None:
        """An operator's TRACK command: report the tracking state at once."""
        self._next_idle = 0.0

    def due(self) -> list[float]:
        """When :meth:`tick` has something to send."""
        due = [self._next_idle]
        if self.cfg.named_value_rate_hz > 0 and self._last_write_t is not None:
            due.append(self._next_named)
        return due

    def tick(self, now: float, link_up: bool) -> None:
        """Between frames (the outbox must be ready): idle tracking status, named values, obstacle
        keepalive (with the link up)."""
        if now >= self._next_idle:
            self._next_idle = now + self.cfg.tracking_status_idle_interval_s
            if not self._tracking_active:
                idle = tracking_image_status_fields(None, 1, 1)
                self.outbox.send(
                    self.cfg.camera_component_id, M.MAVLink_camera_tracking_image_status_message(**idle)
                )
        self._named_values(now)
        if self.cfg.send_obstacle_distance_3d and link_up:
            clear = self.obstacles.keepalive(self._uptime_ms(), now)
            if clear is not None:
                self.outbox.send(self.cfg.onboard_component_id, clear)

    def _named_values(self, now: float) -> None:
        rate = self.cfg.named_value_rate_hz
        if rate <= 0 or now < self._next_named or self._last_write_t is None:
            return
        self._next_named = now + 1.0 / rate
        enc = self.outbox.encoders[self.cfg.onboard_component_id]
        ms = self._uptime_ms()
        vals = [(b"EIS_FPS", self._fps_ema or 0.0), (b"EIS_NTRK", float(self._last_ntracks))]
        if self._last_latency_ms is not None:
            vals.append((b"EIS_LATMS", self._last_latency_ms))
        for name, v in vals:
            enc.named_value_float_send(ms, name, float(v))
            self.outbox.sent()

    # ----------------------------------------------------------------- per frame
    def frame(self, snap: FrameSnapshot, now: float) -> None:
        """Send one frame's messages (the outbox must be ready; a value no message can carry raises)."""
        cfg = self.cfg
        if self._last_write_t is not None and snap.t_write > self._last_write_t:
            inst = 1.0 / (snap.t_write - self._last_write_t)
            self._fps_ema = inst if self._fps_ema is None else 0.9 * self._fps_ema + 0.1 * inst
        self._last_write_t = snap.t_write
        self._last_latency_ms = snap.latency_ms
        self._last_ntracks = snap.n_tracks

        primary = self.selector.update(snap, now)
        if primary is not None or self._tracking_active:
            self.outbox.send(
                cfg.camera_component_id,
                M.MAVLink_camera_tracking_image_status_message(
                    **tracking_image_status_fields(primary, snap.width, snap.height, self._tracking_mode())
                ),
            )
            self._tracking_active = primary is not None
            self._next_idle = now + cfg.tracking_status_idle_interval_s

        onboard = cfg.onboard_component_id
        confirmed = [t for t in snap.targets if t.confirmed]

        # A range whose sigma is too wide for the autopilot to act on stays off ADSB / obstacles
        # (it still reaches Zenoh and the track files with its sigma).
        # Each use has its gate (mavlink.max_range_sigma_rel, adsb_max_range_sigma_rel).
        def too_uncertain(gate: float) -> set[int]:
            return {
                t.track_id
                for t in confirmed
                if t.range_m is not None and range_too_uncertain(t.range_m, t.range_sigma_m, gate)
            }

        adsb_gate = cfg.adsb_max_range_sigma_rel or cfg.max_range_sigma_rel
        uncertain_obst = too_uncertain(cfg.max_range_sigma_rel) if cfg.send_obstacle_distance_3d else set()
        uncertain = too_uncertain(adsb_gate) if cfg.send_adsb else set()
        if uncertain | uncertain_obst:
            self.counters["targets_range_too_uncertain"] += len(uncertain | uncertain_obst)
        if cfg.send_obstacle_distance_3d:
            ranged = (t for t in confirmed if t.track_id not in uncertain_obst)
            for m in self.obstacles.frame(ranged, self._uptime_ms(), now):
                self.outbox.send(onboard, m)
        for t in confirmed:
            skip = adsb_skip_reason(t, cfg.adsb_max_range_m) if cfg.send_adsb else None
            if skip is None and t.track_id in uncertain:
                skip = RANGE_TOO_UNCERTAIN
            if skip is not None:
                self.adsb_skipped.count(skip)
            elif cfg.send_adsb:
                vel = self._geo_velocity(t, snap.frame_timestamp)
                if now - self._adsb_last.get(t.track_id, -math.inf) >= 1.0 / cfg.adsb_rate_hz:
                    self._adsb_last[t.track_id] = now
                    self.outbox.send(
                        onboard,
                        M.MAVLink_adsb_vehicle_message(
                            **adsb_fields(t, cfg.adsb_icao_base, self.simulated, vel, self.camera.fps or 30.0)
                        ),
                    )
            if cfg.statustext and t.label == "drone" and t.track_id not in self._announced:
                self._announce(t, now)
        if len(self._adsb_last) > _MAX_TRACKED_IDS:
            live = {t.track_id for t in snap.targets}
            self._adsb_last = {k: v for k, v in self._adsb_last.items() if k in live}
            self._geo_hist = {k: v for k, v in self._geo_hist.items() if k in live}
            self._vel_cache = {k: v for k, v in self._vel_cache.items() if k in live}

    def _tracking_mode(self) -> int:
        """POINT after the operator's TRACK_POINT, else RECTANGLE (a box is what we track)."""
        if self.selector.mode == M.CAMERA_TRACKING_MODE_POINT:
            return M.CAMERA_TRACKING_MODE_POINT
        return M.CAMERA_TRACKING_MODE_RECTANGLE

    def _geo_velocity(self, t: TargetInfo, ts: float) -> tuple[float, float, float] | None:
        """NED velocity of a geolocated target from its positions >= 0.2 s apart (None until known)."""
        g = t.geo
        prev = self._geo_hist.get(t.track_id)
        if prev is None:
            self._geo_hist[t.track_id] = (ts, g.lat_deg, g.lon_deg, g.alt_m)
            return None
        dt = ts - prev[0]
        if dt < _MIN_VELOCITY_DT_S:
            return self._vel_cache.get(t.track_id)
        dn = math.radians(g.lat_deg - prev[1]) * 6371000.0
        de = math.radians(g.lon_deg - prev[2]) * 6371000.0 * math.cos(math.radians(g.lat_deg))
        vel = (dn / dt, de / dt, -(g.alt_m - prev[3]) / dt)
        self._geo_hist[t.track_id] = (ts, g.lat_deg, g.lon_deg, g.alt_m)
        self._vel_cache[t.track_id] = vel
        return vel

    def _announce(self, t: TargetInfo, now: float) -> None:
        self._announced[t.track_id] = None
        while len(self._announced) > _MAX_ANNOUNCED:
            self._announced.popitem(last=False)
        if now - self._last_statustext < self.cfg.statustext_min_interval_s:
            self._statustext_suppressed += 1
            return
        self._last_statustext = now
        text = f"EyeInSky: drone, track {t.track_id}"
        if t.bearing is not None:
            text += f" az {math.degrees(t.bearing.az_body):.0f} el {math.degrees(t.bearing.el_body):.0f}"
        if t.range_m is not None:
            text += f" {t.range_m:.0f}m"
        if self._statustext_suppressed:
            text += f" (+{self._statustext_suppressed} more)"
            self._statustext_suppressed = 0
        self.outbox.encoders[self.cfg.onboard_component_id].statustext_send(
            M.MAV_SEVERITY_WARNING, text.encode("ascii")[:50]
        )
        self.outbox.sent()
        self.counters["statustext"] += 1
