"""MAVLink output sink: the output side of :class:`mavlink_bridge.bridge.MavlinkBridge`.

Wiring in the pipeline (the bridge owns the connection; attitude flows in, targets flow out)::

    att_buf = AttitudeBuffer(...)            # perception.egomotion
    pos_buf = <anything with push(VehiclePosition)>
    sink = build_mavlink_sink(cfg.mavlink, att_buf, pos_buf)   # None when cfg.mavlink.url is None
    sink.bridge.start()                      # as early as possible: attitude flows before frame 1
    ...
    sink.open(ctx)                           # starts the bridge too if not started yet
    for result in results:
        sink.write(result)                   # enqueue only, never blocks (drop-oldest)
    sink.close()                             # stops the bridge
    sink.bridge.status()                     # link state for the status topic / logs

``egomotion.update(frame, att_buf.at(frame.timestamp))`` then sees attitude samples in host
monotonic time (TIMESYNC-mapped), so frame timestamps must be host monotonic too.
"""

from __future__ import annotations

import logging
import time
from typing import Any

from app.sinks.base import RunContext
from mavlink_bridge.bridge import MavlinkBridge, PushTarget
from mavlink_bridge.config import MavlinkConfig
from mavlink_bridge.targets import snapshot_from_result
from perception.types import FrameResult

log = logging.getLogger(__name__)


class MavlinkSink:
    """Sends each frame's targets over the bridge; ``write`` copies and enqueues, nothing more."""

    name = "mavlink"

    def __init__(self, bridge: MavlinkBridge, owns_bridge: bool = True) -> None:
        self.bridge = bridge
        self.owns_bridge = owns_bridge
        self.frames = 0
        self.attitude_meter = None  # app.runtime.attitude_starvation.StarvationMeter, set by the session

    def open(self, ctx: RunContext) -> None:
        """Tell the bridge the video geometry and start it if the pipeline has not already."""
        intr = ctx.intrinsics
        if intr is not None:
            self.bridge.set_video(intr.width, intr.height, ctx.fps, intr.hfov_rad, ctx.simulated)
        else:
            self.bridge.simulated = ctx.simulated
        if not self.bridge.running:
            self.bridge.start()

    def write(self, result: FrameResult) -> None:
        """Queue the frame's targets (non-blocking; the oldest queued frame is dropped when full)."""
        self.frames += 1
        self.bridge.submit(snapshot_from_result(result, time.monotonic()))

    def close(self) -> None:
        """Stop the bridge if this sink owns it (queued frames are sent first when the link allows)."""
        if self.owns_bridge:
            end = time.monotonic() + 0.5
            while self.bridge.pending_frames() and time.monotonic() < end and self.bridge.running:
                time.sleep(0.01)
            self.bridge.stop()

    def report(self) -> dict[str, Any]:
        """For the run summary: confirmed targets withheld from ADSB_VEHICLE, by reason."""
        return {"adsb_skipped": self.bridge.adsb_skipped.as_dict()}

    def status(self) -> dict[str, Any]:
        """The bridge's link status (see :meth:`MavlinkBridge.status`)."""
        return self.bridge.status()


def build_mavlink_sink(
    cfg: MavlinkConfig, attitude_buffer: PushTarget | None = None, position_buffer: PushTarget | None = None
) -> MavlinkSink | None:
    """A sink with its own bridge feeding ``attitude_buffer`` / ``position_buffer``; None when disabled."""
    if cfg.url is None:
        return None
    return MavlinkSink(MavlinkBridge(cfg, attitude_buffer, position_buffer), owns_bridge=True)
