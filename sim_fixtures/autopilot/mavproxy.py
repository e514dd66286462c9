"""A MAVProxy stand-in: what ``mavproxy.py --master M --out A --out B`` does with traffic.

- It sends its own 1 Hz GCS heartbeat to the master.
- Everything from the master goes to every output.
- Traffic from an output goes to the master only, never to the other outputs: a companion on one
  output is invisible to a GCS on another (the wiring that hid the camera from QGC).
- Every ``stream_request_interval_s`` (MAVProxy: 15 s) it sends REQUEST_DATA_STREAM ALL at
  ``stream_rate_hz`` (MAVProxy's default 4) to the master, which resets every stream of that link.
"""

from __future__ import annotations

import contextlib
import select
import threading
import time
from collections.abc import Sequence

from mavlink_bridge.mav import connect
from mavlink_bridge.mav import mavlink2 as M


class FakeMavProxy:
    """Forwards between a master link and outputs in a background thread, as MAVProxy does."""

    def __init__(
        self,
        master: str,
        outs: Sequence[str],
        *,
        stream_rate_hz: int = 4,
        stream_request_interval_s: float = 15.0,
        first_request_s: float = 0.2,
        system_id: int = 255,
        component_id: int = 230,
    ) -> None:
        self.master_url, self.out_urls = master, list(outs)
        self.stream_rate_hz = stream_rate_hz
        self.stream_request_interval_s = stream_request_interval_s
        self.first_request_s = first_request_s
        self.system_id, self.component_id = system_id, component_id
        self.to_master: dict[str, int] = {}
        self.to_outs: dict[str, int] = {}
        self.stream_requests_sent = 0
        self._stop = threading.Event()
        self._ready = threading.Event()
        self._thread: threading.Thread | None = None
        self.error: BaseException | None = None

    def start(self, timeout: float = 5.0) -> FakeMavProxy:
        self._thread = threading.Thread(target=self._run, name="fake-mavproxy", daemon=True)
        self._thread.start()
        if not self._ready.wait(timeout) or self.error is not None:
            raise RuntimeError(f"fake MAVProxy did not start: {self.error}")
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(3.0)
            self._thread = None

    def __enter__(self) -> FakeMavProxy:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()

    def _run(self) -> None:
        conns = []
        try:
            master = connect(self.master_url, self.system_id, self.component_id)
            conns.append(master)
            outs = [connect(u, self.system_id, self.component_id) for u in self.out_urls]
            conns += outs
        except Exception as exc:
            self.error = exc
            self._ready.set()
            for c in conns:
                with contextlib.suppress(Exception):
                    c.close()
            return
        self._ready.set()
        next_req = time.monotonic() + self.first_request_s
        next_hb = 0.0
        try:
            while not self._stop.is_set():
                fds = {c.fd: c for c in conns if c.fd is not None}
                r, _, _ = select.select(list(fds), [], [], 0.02)
                for fd in r:
                    src = fds[fd]
                    for _ in range(200):
                        try:
                            msg = src.recv_msg()
                        except Exception:
                            continue
                        if msg is None:
                            break
                        if msg.get_type() == "BAD_DATA":
                            continue
                        buf = msg.get_msgbuf()
                        if src is master:
                            for o in outs:
                                o.write(buf)
                            self.to_outs[msg.get_type()] = self.to_outs.get(msg.get_type(), 0) + 1
                        else:
                            master.write(buf)
                            self.to_master[msg.get_type()] = self.to_master.get(msg.get_type(), 0) + 1
                now = time.monotonic()
                if now >= next_hb:  # MAVProxy's own 1 Hz GCS heartbeat to the master
                    next_hb = now + 1.0
                    master.mav.heartbeat_send(
                        M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, M.MAV_STATE_ACTIVE
                    )
                if self.stream_request_interval_s > 0 and now >= next_req:
                    next_req = now + self.stream_request_interval_s
                    master.mav.request_data_stream_send(1, 1, M.MAV_DATA_STREAM_ALL, self.stream_rate_hz, 1)
                    self.stream_requests_sent += 1
        except Exception as exc:
            self.error = exc
        finally:
            for c in conns:
                with contextlib.suppress(Exception):
                    c.close()
