"""Company for a benchmark: busy ``nice -n 15`` processes and, optionally, an H.264 stream encoder.

A companion computer shares its cores with the video encoder, a MAVLink router and more. Latency
measured alone says little about latency there: onnxruntime's spinning worker threads, for one,
compete with every neighbour. ``co_load(n, encoder=...)`` starts the company before a measurement and
ends it after, the processes it started and no others.

The encoder is PyAV's libx264 (``ultrafast``, ``zerolatency``, as a live stream is encoded) paced at
its frame rate, in a process of normal priority like a real streamer.
"""

from __future__ import annotations

import contextlib
import subprocess
import sys
from collections.abc import Iterator

BUSY = "while True: pass"
ENCODER = """
import sys, time
import av, numpy as np
w, h, fps = int(sys.argv[1]), int(sys.argv[2]), float(sys.argv[3])
out = av.open("/dev/null", "w", format="h264")
s = out.add_stream("libx264", rate=int(fps))
s.width, s.height, s.pix_fmt = w, h, "yuv420p"
s.options = {"preset": "ultrafast", "tune": "zerolatency"}
rng = np.random.default_rng(0)
base = rng.integers(0, 255, (h, w, 3), dtype=np.uint8)
t0, k = time.monotonic(), 0
while True:
    img = np.roll(base, k, axis=1)
    for p in s.encode(av.VideoFrame.from_ndarray(img, format="rgb24")):
        out.mux(p)
    k += 1
    time.sleep(max(0.0, t0 + k / fps - time.monotonic()))
"""


def _encoder_available() -> bool:
    try:
        import av

        return "libx264" in av.codecs_available
    except ImportError:
        return False


@contextlib.contextmanager
def co_load(n_busy: int, encoder: tuple[int, int, float] | None = None) -> Iterator[list[str]]:
    """Run ``n_busy`` busy-looping ``nice -n 15`` Python processes and, when ``encoder`` =
    (width, height, fps) is given and PyAV has libx264, a paced H.264 encoder, for the ``with`` body.

    Yields a description of the company, one entry per kind.
    """
    procs: list[subprocess.Popen] = []
    what: list[str] = []
    try:
        for _ in range(n_busy):
            procs.append(subprocess.Popen(["nice", "-n", "15", sys.executable, "-c", BUSY]))
        if n_busy:
            what.append(f"{n_busy} busy nice -n 15 process{'es' if n_busy > 1 else ''}")
        if encoder is not None:
            if _encoder_available():
                w, h, fps = encoder
                procs.append(subprocess.Popen([sys.executable, "-c", ENCODER, str(w), str(h), str(fps)]))
                what.append(f"H.264 encoder {w}x{h} at {fps:g} fps (libx264 ultrafast)")
            else:
                what.append("no H.264 encoder (PyAV without libx264)")
        yield what
    finally:
        for p in procs:
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=5)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
