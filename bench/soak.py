"""Soak test: the whole app on a live-like source with MAVLink, Zenoh and video, for minutes.

    python -m bench.soak --minutes 30 [--fps 10] [--scenario M2] [--no-zenoh] [--no-video]

The source renders a simulated scenario in a loop, paced like a camera (host-clock timestamps,
frames skipped when the pipeline falls behind, as a live camera drops them), without the
simulator's attitude: attitude comes over MAVLink from a fake autopilot on loopback, through the
bridge, as in flight. Zenoh publishes on loopback; the annotated video is written. Every
``--sample-s`` the process RSS is sampled. Printed: fps and latency p50/p99 per minute, RSS
start / peak / end, the RSS slope and growth after warm-up (goal: < 5 % growth over 30 min),
drops, and the MAVLink counters. Results go to ``<out>/soak.json`` and ``soak.md``.
"""

from __future__ import annotations

import argparse
import os
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

from app.sources.base import SourceInfo, SourceItem
from bench.common import DEFAULT_OUT, load_average, machine, md_table, write_result
from perception.types import Frame, FrameResult


def rss_bytes() -> int:
    """Resident set size of this process (Linux /proc; 0 elsewhere)."""
    try:
        return int(Path("/proc/self/statm").read_text().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError):
        return 0


class LiveLoop:
    """A simulated scenario rendered over and over, paced at ``fps``, stamped with host time."""

    def __init__(
        self, scenario: str, fps: float, seconds: float, width: int = 360, height: int = 360
    ) -> None:
        from app.sources.sim_source import SimSource

        self._make = lambda: SimSource(scenario, fps=fps, width=width, height=height)
        first = self._make()
        self.info = SourceInfo(f"soak:sim:{scenario}", "rgb", fps, first.info.intrinsics, live=True)
        self.warnings: list[str] = []
        self.fps, self.seconds = fps, seconds
        self.dropped = 0
        self._stop = False

    def __iter__(self):
        period = 1.0 / self.fps
        t_next = time.monotonic()
        end = t_next + self.seconds
        seq = 0
        while not self._stop:
            for item in self._make():
                now = time.monotonic()
                if now >= end or self._stop:
                    return
                if now > t_next + period:  # behind: a camera would have dropped the frames missed
                    missed = int((now - t_next) / period)
                    self.dropped += missed
                    t_next += missed * period
                time.sleep(max(0.0, t_next - now))
                t_next += period
                f = item.frame
                frame = Frame(
                    f.image, time.monotonic(), seq, f.modality, f.intrinsics, source_id=self.info.name
                )
                seq += 1
                yield SourceItem(frame=frame)  # attitude comes from the MAVLink bridge

    def close(self) -> None:
        self._stop = True


class SoakProbe:
    """A sink that records when each result was written and the pipeline time it took."""

    name = "soak_probe"

    def __init__(self) -> None:
        self.t: list[float] = []
        self.total_ms: list[float] = []
        self.cue: list[str] = []

    def open(self, ctx) -> None:
        pass

    def write(self, result: FrameResult) -> None:
        self.t.append(time.monotonic())
        self.total_ms.append(float(result.timings_ms.get("total", 0.0)))
        self.cue.append(result.homography.source)

    def close(self) -> None:
        pass


class RssSampler(threading.Thread):
    """Samples :func:`rss_bytes` every ``every_s`` until stopped."""

    def __init__(self, every_s: float) -> None:
        super().__init__(name="rss-sampler", daemon=True)
        self.every_s = every_s
        self.samples: list[tuple[float, int]] = []
        self._halt = threading.Event()

    def run(self) -> None:
        while not self._halt.is_set():
            self.samples.append((time.monotonic(), rss_bytes()))
            self._halt.wait(self.every_s)

    def stop(self) -> None:
        self._halt.set()
        self.join(5.0)
        self.samples.append((time.monotonic(), rss_bytes()))


def rss_report(samples: list[tuple[float, int]], warmup_s: float) -> dict[str, Any]:
    """RSS start/peak/end (MB) and, after ``warmup_s``, the least-squares slope (MB/min) and growth (%)."""
    t0 = samples[0][0]
    mb = [(t - t0, b / 2**20) for t, b in samples]
    after = [(t, m) for t, m in mb if t >= warmup_s] or mb[-2:]
    out: dict[str, Any] = {
        "start_mb": round(mb[0][1], 1),
        "peak_mb": round(max(m for _, m in mb), 1),
        "end_mb": round(mb[-1][1], 1),
        "warmup_s": warmup_s,
        "after_warmup_mb": round(after[0][1], 1),
    }
    if len(after) >= 2 and after[-1][0] > after[0][0]:
        ts, ms = np.array([t for t, _ in after]), np.array([m for _, m in after])
        out["slope_mb_per_min"] = round(float(np.polyfit(ts / 60.0, ms, 1)[0]), 3)
        out["growth_after_warmup_pct"] = round(100.0 * (ms[-1] - ms[0]) / ms[0], 2) if ms[0] > 0 else None
    else:
        out["slope_mb_per_min"] = out["growth_after_warmup_pct"] = None
    return out


def per_minute(
    probe: SoakProbe, t_start: float, bucket_s: float = 60.0, rss: list[tuple[float, int]] | None = None
) -> list[dict[str, Any]]:
    """fps, latency p50/p99, the IMU-cue share and the last RSS sample for each ``bucket_s`` of the run."""
    rows: dict[int, list[int]] = {}
    for i, t in enumerate(probe.t):
        rows.setdefault(int((t - t_start) // bucket_s), []).append(i)
    out = []
    for k in sorted(rows):
        idx = rows[k]
        lat = np.array([probe.total_ms[i] for i in idx])
        span = min(bucket_s, (probe.t[idx[-1]] - t_start) - k * bucket_s) if idx else bucket_s
        out.append(
            {
                "minute": k + 1,
                "frames": len(idx),
                "fps": round(len(idx) / max(span, 1e-3), 2),
                "p50_ms": round(float(np.percentile(lat, 50)), 1),
                "p99_ms": round(float(np.percentile(lat, 99)), 1),
                "imu_cue_share": round(sum(1 for i in idx if "imu" in probe.cue[i]) / len(idx), 3),
                "rss_mb": _rss_at(rss, t_start + (k + 1) * bucket_s),
            }
        )
    return out


def _rss_at(rss: list[tuple[float, int]] | None, t: float) -> float | None:
    """The last RSS sample (MB) taken at or before host time ``t``."""
    before = [b for ts, b in (rss or []) if ts <= t]
    return round(before[-1] / 2**20, 1) if before else None


def run_soak(args: argparse.Namespace) -> dict[str, Any]:
    """One soak run; returns the report (also written under ``args.out``)."""
    from app.config import load_app_config
    from app.runtime.session import run_session
    from mavlink_bridge.testing import free_udp_port
    from sim_fixtures.fake_autopilot import FakeAutopilot, synthetic_telemetry

    seconds = args.minutes * 60.0
    out_dir = Path(args.out) / time.strftime("soak-%Y%m%d-%H%M%S", time.gmtime())
    mav_port, z_port = free_udp_port(), free_udp_port()
    overrides: dict[str, Any] = {
        "mavlink": {"url": f"udpin:127.0.0.1:{mav_port}", "system_id": 1},
        "runtime": {"progress": False, "evaluate": False},
        "outputs": {"video": not args.no_video},
    }
    if not args.no_zenoh:
        overrides["zenoh"] = {"enabled": True, "listen": [f"tcp/127.0.0.1:{z_port}"], "video": True}
    cfg = load_app_config(overrides=overrides)
    source = LiveLoop(args.scenario, args.fps, seconds)
    probe = SoakProbe()
    sampler = RssSampler(args.sample_s)
    # record_limit: the fake autopilot's own test records (20,000 by default) would be counted as app RSS
    with FakeAutopilot(f"udpout:127.0.0.1:{mav_port}", synthetic_telemetry(120.0), record_limit=64):
        sampler.start()
        t_start = time.monotonic()
        summary = run_session(cfg, out_dir, source=source, extra_sinks=[probe])
        sampler.stop()
    warmup = min(60.0, 0.2 * seconds)
    bucket_s = 60.0 if seconds >= 120 else max(1.0, seconds / 4)
    report = {
        "minutes": args.minutes,
        "fps_target": args.fps,
        "scenario": args.scenario,
        "rss": rss_report(sampler.samples, warmup),
        "bucket_s": bucket_s,
        "per_minute": per_minute(probe, t_start, bucket_s, sampler.samples),
        "rss_samples_mb": [[round(t - t_start, 1), round(b / 2**20, 1)] for t, b in sampler.samples[::6]],
        "frames": summary["frames"],
        "source_dropped": source.dropped,
        "sink_dropped": summary["frames_dropped"]["sinks"],
        "mavlink": summary.get("mavlink"),
        "warnings": summary["warnings"],
        "run_dir": str(out_dir),
        "machine": machine(),
        "load": load_average(),
    }
    return report


def format_report(r: dict[str, Any]) -> str:
    """The printed tables."""
    rows = [
        [m["minute"], m["frames"], m["fps"], m["p50_ms"], m["p99_ms"], m["imu_cue_share"], m.get("rss_mb")]
        for m in r["per_minute"]
    ]
    lines = [
        f"soak: {r['minutes']} min, target {r['fps_target']} fps, sim:{r['scenario']} looped, "
        "MAVLink + Zenoh + video",
        md_table(
            [f"{r['bucket_s']:.0f}-s bucket", "frames", "fps", "p50 ms", "p99 ms", "IMU cue share", "RSS MB"],
            rows,
        ),
        "",
    ]
    rss = r["rss"]
    lines.append(
        md_table(
            ["RSS start MB", "peak MB", "end MB", f"after {rss['warmup_s']:.0f}-s warm-up MB", "slope MB/min",
             "growth %"],
            [[rss["start_mb"], rss["peak_mb"], rss["end_mb"], rss["after_warmup_mb"], rss["slope_mb_per_min"],
              rss["growth_after_warmup_pct"]]],
        )
    )  # fmt: skip
    mav = r.get("mavlink") or {}
    lines += [
        "",
        f"frames {r['frames']}; dropped: source {r['source_dropped']}, sinks {r['sink_dropped']}",
        f"mavlink: rx {mav.get('rx')}, rejected {mav.get('rejected')}, reboots {mav.get('reboots')}, "
        f"attitude {mav.get('attitude_rate_hz')} Hz",
        f"warnings: {r['warnings'] or 'none'}",
        f"machine: {r['machine']}; {r['load']}",
    ]
    g = rss["growth_after_warmup_pct"]
    if g is not None:
        lines.append(
            f"RSS growth after warm-up {g:.2f} % ({'meets' if g < 5.0 else 'misses'} the < 5 % goal)"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m bench.soak", description=__doc__.split("\n\n")[0])
    p.add_argument("--minutes", type=float, default=30.0, help="run length (default 30)")
    p.add_argument("--fps", type=float, default=10.0, help="camera rate of the live-like source")
    p.add_argument("--scenario", default="M2", help="simulated scenario looped as the camera")
    p.add_argument("--sample-s", type=float, default=5.0, help="RSS sampling period")
    p.add_argument("--no-zenoh", action="store_true")
    p.add_argument("--no-video", action="store_true")
    p.add_argument("--out", default=str(DEFAULT_OUT), help="results and the run directory go here")
    args = p.parse_args(argv)
    if args.minutes <= 0 or args.fps <= 0:
        p.error("--minutes and --fps must be > 0")
    report = run_soak(args)
    text = format_report(report)
    print(text)
    write_result(Path(args.out), "soak", report, text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
