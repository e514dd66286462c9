"""What the bridge sends about targets: per-frame snapshots, the primary target, message fields."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from mavlink_bridge import skip_reasons
from mavlink_bridge.mav import mavlink2
from perception.types import Bearing, FrameResult, GeoPoint, TrackState

EMITTER_BY_LABEL = {
    "drone": mavlink2.ADSB_EMITTER_TYPE_UAV,
    "airplane": mavlink2.ADSB_EMITTER_TYPE_LIGHT,
    "helicopter": mavlink2.ADSB_EMITTER_TYPE_ROTOCRAFT,
    "bird": mavlink2.ADSB_EMITTER_TYPE_POINT_OBSTACLE,
}  # any other label (``unknown`` included) is ADSB_EMITTER_TYPE_NO_INFO: we do not guess a type
CALLSIGN_PREFIX = {"drone": "DRN", "airplane": "AIR", "helicopter": "HEL", "bird": "BRD"}


class TargetInfo(NamedTuple):
    """The part of a :class:`Track` the MAVLink output needs (immutable, safe across threads).

    A NamedTuple because the pipeline thread builds one per track per frame (cheap to create).
    """

    track_id: int
    box: tuple[float, float, float, float]
    score: float
    confirmed: bool
    coasting: bool  # not matched to a detection this frame
    label: str
    bearing: Bearing | None = None
    range_m: float | None = None
    geo: GeoPoint | None = None
    frames_since_seen: int = 0  # frames since a detection last matched the track
    range_sigma_m: float | None = None


@dataclass(frozen=True)
class FrameSnapshot:
    """One frame's output, handed from the pipeline thread to the bridge thread."""

    t_write: float  # host monotonic when the sink got it
    frame_timestamp: float
    width: int
    height: int
    targets: tuple[TargetInfo, ...]
    latency_ms: float | None
    n_tracks: int


def snapshot_from_result(result: FrameResult, t_write: float) -> FrameSnapshot:
    """Copy what the output needs out of a :class:`FrameResult` (tentative/removed tracks are skipped)."""
    targets = []
    confirmed_state, lost_state = TrackState.CONFIRMED, TrackState.LOST
    for tr in result.tracks:
        state = tr.state
        confirmed = state == confirmed_state
        lost = not confirmed and state == lost_state
        if not (confirmed or lost):
            continue
        b = tr.box.tolist() if isinstance(tr.box, np.ndarray) else [float(v) for v in tr.box]
        targets.append(
            TargetInfo(
                int(tr.track_id),
                (b[0], b[1], b[2], b[3]),
                float(tr.score),
                confirmed,
                lost or tr.time_since_update > 0,
                str(tr.label),
                tr.bearing,
                None if tr.range is None else float(tr.range.range_m),
                tr.geo,
                int(tr.time_since_update),
                None if tr.range is None else float(tr.range.sigma_m),
            )
        )
    tm = result.timings_ms or {}
    latency = tm.get("total")
    if latency is None and tm:
        latency = float(sum(v for v in tm.values() if isinstance(v, int | float)))
    return FrameSnapshot(
        t_write=t_write,
        frame_timestamp=float(result.frame.timestamp),
        width=int(result.frame.width),
        height=int(result.frame.height),
        targets=tuple(targets),
        latency_ms=latency,
        n_tracks=sum(1 for t in targets if t.confirmed),
    )


def _norm_box(box, w: int, h: int) -> tuple[float, float, float, float]:
    x1, y1, x2, y2 = box
    return (
        min(1.0, max(0.0, x1 / w)),
        min(1.0, max(0.0, y1 / h)),
        min(1.0, max(0.0, x2 / w)),
        min(1.0, max(0.0, y2 / h)),
    )


def box_iou(a, b) -> float:
    """Intersection over union of two ``(x1, y1, x2, y2)`` boxes (0 when either is empty)."""
    ix = max(0.0, min(a[2], b[2]) - max(a[0], b[0]))
    iy = max(0.0, min(a[3], b[3]) - max(a[1], b[1]))
    inter = ix * iy
    union = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter
    return inter / union if union > 0 else 0.0


class PrimarySelector:
    """Chooses the one target CAMERA_TRACKING_IMAGE_STATUS reports.

    A GCS picks it with MAV_CMD_CAMERA_TRACK_POINT (nearest track to the point) or
    MAV_CMD_CAMERA_TRACK_RECTANGLE (best overlap); MAV_CMD_CAMERA_STOP_TRACKING clears it and
    stops automatic selection until the next TRACK command. Without a command the best confirmed
    track is reported when ``auto`` (drones first, then score; the current choice is kept while
    it lives). Coordinates are normalised 0..1 of the image.
    """

    def __init__(self, auto: bool = True, pending_s: float = 2.0) -> None:
        self.auto = auto
        self.stopped = False
        self.locked_id: int | None = None
        self.mode = mavlink2.CAMERA_TRACKING_MODE_NONE
        self._auto_id: int | None = None
        self._pending: tuple[str, tuple[float, ...], float] | None = None
        self._pending_s = pending_s
        self._last: FrameSnapshot | None = None

    def track_point(self, x: float, y: float, now: float) -> int | None:
        """Select the track nearest (x, y); returns its id (None: none visible yet, kept pending)."""
        self.stopped, self.mode = False, mavlink2.CAMERA_TRACKING_MODE_POINT
        self._pending = ("point", (x, y), now)
        return self._resolve(now)

    def track_rectangle(self, x1: float, y1: float, x2: float, y2: float, now: float) -> int | None:
        """Select the track overlapping the rectangle best (or nearest its centre when none overlaps)."""
        self.stopped, self.mode = False, mavlink2.CAMERA_TRACKING_MODE_RECTANGLE
        self._pending = ("rect", (min(x1, x2), min(y1, y2), max(x1, x2), max(y1, y2)), now)
        return self._resolve(now)

    def stop(self) -> None:
        """No primary target until the next TRACK command."""
        self.stopped, self.locked_id, self._pending, self._auto_id = True, None, None, None
        self.mode = mavlink2.CAMERA_TRACKING_MODE_NONE

    def _resolve(self, now: float) -> int | None:
        if self._pending is None or self._last is None:
            return None
        kind, args, t0 = self._pending
        if now - t0 > self._pending_s:
            self._pending = None
            return None
        snap = self._last
        cands = [(t, _norm_box(t.box, snap.width, snap.height)) for t in snap.targets]
        if not cands:
            return None
        if kind == "point":
            px, py = args

            def cost(c):
                x1, y1, x2, y2 = c[1]
                dx = max(x1 - px, 0.0, px - x2)
                dy = max(y1 - py, 0.0, py - y2)
                cx, cy = (x1 + x2) / 2, (y1 + y2) / 2
                return (math.hypot(dx, dy), math.hypot(cx - px, cy - py))

            best = min(cands, key=cost)[0]
        else:
            best_iou = max(cands, key=lambda c: box_iou(c[1], args))
            if box_iou(best_iou[1], args) > 0:
                best = best_iou[0]
            else:
                mx, my = (args[0] + args[2]) / 2, (args[1] + args[3]) / 2
                best = min(
                    cands,
                    key=lambda c: math.hypot((c[1][0] + c[1][2]) / 2 - mx, (c[1][1] + c[1][3]) / 2 - my),
                )[0]
        self.locked_id, self._pending = best.track_id, None
        return best.track_id

    def update(self, snap: FrameSnapshot, now: float) -> TargetInfo | None:
        """The primary target in this frame (None: nothing to report)."""
        self._last = snap
        self._resolve(now)
        by_id = {t.track_id: t for t in snap.targets}
        if self.locked_id is not None:
            t = by_id.get(self.locked_id)
            if t is not None:
                return t
            self.locked_id = None  # the commanded target is gone
            self.mode = mavlink2.CAMERA_TRACKING_MODE_NONE
        if self.stopped or not self.auto or self._pending is not None:
            return None
        if self._auto_id in by_id and by_id[self._auto_id].confirmed:
            return by_id[self._auto_id]
        confirmed = [t for t in snap.targets if t.confirmed]
        if not confirmed:
            self._auto_id = None
            return None
        best = max(confirmed, key=lambda t: (t.label == "drone", t.score))
        self._auto_id = best.track_id
        return best


def tracking_image_status_fields(
    target: TargetInfo | None, width: int, height: int, mode: int = mavlink2.CAMERA_TRACKING_MODE_RECTANGLE
) -> dict:
    """CAMERA_TRACKING_IMAGE_STATUS fields: the target's box as a normalised rectangle, or IDLE.

    ``mode`` is what the operator asked for (POINT after MAV_CMD_CAMERA_TRACK_POINT); the point,
    radius and rectangle are all filled either way, so a GCS drawing either shape finds its fields.
    """
    if target is None:
        nan = float("nan")
        return dict(
            tracking_status=mavlink2.CAMERA_TRACKING_STATUS_FLAGS_IDLE,
            tracking_mode=mavlink2.CAMERA_TRACKING_MODE_NONE,
            target_data=0,
            point_x=nan,
            point_y=nan,
            radius=nan,
            rec_top_x=nan,
            rec_top_y=nan,
            rec_bottom_x=nan,
            rec_bottom_y=nan,
        )
    x1, y1, x2, y2 = _norm_box(target.box, width, height)
    status = mavlink2.CAMERA_TRACKING_STATUS_FLAGS_ACTIVE
    if target.coasting:
        status |= mavlink2.CAMERA_TRACKING_STATUS_FLAGS_COASTING
    return dict(
        tracking_status=status,
        tracking_mode=mode,
        target_data=mavlink2.CAMERA_TRACKING_TARGET_DATA_IN_STATUS,
        point_x=(x1 + x2) / 2,
        point_y=(y1 + y2) / 2,
        radius=max(x2 - x1, y2 - y1) / 2,
        rec_top_x=x1,
        rec_top_y=y1,
        rec_bottom_x=x2,
        rec_bottom_y=y2,
    )


def callsign(target: TargetInfo) -> str:
    """8-character ADS-B callsign, e.g. ``DRN0042``."""
    return f"{CALLSIGN_PREFIX.get(target.label, 'UNK')}{target.track_id % 10000:04d}"


def adsb_skip_reason(target: TargetInfo, max_range_m: float) -> str | None:
    """Why ``target`` must not go out as ADSB_VEHICLE (a :mod:`skip_reasons` name), or None to send it.

    A position from a range we do not know, or one no size prior can explain, would put a phantom
    on the map and in the autopilot's avoidance; it is withheld and counted instead.
    """
    g = target.geo
    if g is None:
        return skip_reasons.NO_GEOLOCATION
    if not all(math.isfinite(v) for v in (g.lat_deg, g.lon_deg, g.alt_m)):
        return skip_reasons.GEO_NOT_FINITE
    r = target.range_m
    if r is None:
        return skip_reasons.RANGE_UNKNOWN
    if not math.isfinite(r) or r <= 0.0 or r > max_range_m:
        return skip_reasons.RANGE_IMPLAUSIBLE
    return None


def adsb_fields(
    target: TargetInfo,
    icao_base: int,
    simulated: bool,
    velocity_ned: tuple[float, float, float] | None,
    fps: float = 30.0,
) -> dict:
    """ADSB_VEHICLE fields for a geolocated target (altitude geometric AMSL, mm).

    Flags claim only what is known: coordinates, altitude and callsign always; heading and
    velocity once two positions give a velocity (QGC draws the target from VALID_COORDS alone and
    turns its icon by a valid heading). No squawk: there is no transponder, so the squawk is 0 and
    VALID_SQUAWK stays clear. ``tslc`` is the seconds since a detection last matched the track
    (0 while it is seen; QGC drops a report whose tslc is too old).
    """
    g = target.geo
    assert g is not None
    known = velocity_ned is not None and all(math.isfinite(v) for v in velocity_ned)
    vn, ve, vd = velocity_ned if known else (0.0, 0.0, 0.0)
    heading = (math.degrees(math.atan2(ve, vn)) + 360.0) % 360.0
    flags = (
        mavlink2.ADSB_FLAGS_VALID_COORDS
        | mavlink2.ADSB_FLAGS_VALID_ALTITUDE
        | mavlink2.ADSB_FLAGS_VALID_CALLSIGN
    )
    if known:
        flags |= (
            mavlink2.ADSB_FLAGS_VALID_HEADING
            | mavlink2.ADSB_FLAGS_VALID_VELOCITY
            | mavlink2.ADSB_FLAGS_VERTICAL_VELOCITY_VALID
        )
    if simulated:
        flags |= mavlink2.ADSB_FLAGS_SIMULATED
    tslc = min(255, int(target.frames_since_seen / fps)) if fps > 0 else 0
    return dict(
        ICAO_address=icao_base + (target.track_id % 0xFFFF),
        lat=int(round(g.lat_deg * 1e7)),
        lon=int(round(g.lon_deg * 1e7)),
        altitude_type=mavlink2.ADSB_ALTITUDE_TYPE_GEOMETRIC,
        altitude=int(round(g.alt_m * 1000.0)),
        heading=int(round(heading * 100)) % 36000,
        hor_velocity=min(65535, int(round(math.hypot(vn, ve) * 100))),
        ver_velocity=max(-32768, min(32767, int(round(-vd * 100)))),
        callsign=callsign(target).encode("ascii"),
        emitter_type=EMITTER_BY_LABEL.get(target.label, mavlink2.ADSB_EMITTER_TYPE_NO_INFO),
        tslc=tslc,
        flags=flags,
        squawk=0,
    )


def obstacle_xyz_frd(target: TargetInfo) -> tuple[float, float, float] | None:
    """Target position in the vehicle body FRD frame from its body bearing and range (metres)."""
    b, r = target.bearing, target.range_m
    if b is None or r is None or not math.isfinite(r) or r <= 0:
        return None
    ce = math.cos(b.el_body)
    # el positive up, z down: z = -r sin(el).
    return (r * ce * math.cos(b.az_body), r * ce * math.sin(b.az_body), -r * math.sin(b.el_body))


# ArduPilot repacks OBSTACLE_DISTANCE_3D into DISTANCE_SENSOR as uint16 centimetres: 655.35 m is the
# most its proximity output can hold (a larger max_distance wraps, 2000 m reads 33.92 m).
OBSTACLE_MAX_DISTANCE_M = 655.0


def obstacle_in_range(xyz: tuple[float, float, float], min_m: float, max_m: float) -> bool:
    """Whether ArduPilot's proximity backend would use an obstacle at ``xyz`` (FRD metres)."""
    r = math.sqrt(xyz[0] * xyz[0] + xyz[1] * xyz[1] + xyz[2] * xyz[2])
    return min_m <= r <= max_m and r > 0
