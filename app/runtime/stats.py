"""Per-stage latency statistics and the run summary (summary.json and the printed table)."""

from __future__ import annotations

from collections import Counter, defaultdict
from dataclasses import dataclass, field
from typing import Any

import numpy as np


def latency_stats(samples_ms: list[float]) -> dict[str, float]:
    """Mean, median, p99 and max of a list of milliseconds (empty list: all zero)."""
    if not samples_ms:
        return {"mean": 0.0, "p50": 0.0, "p99": 0.0, "max": 0.0, "n": 0}
    a = np.asarray(samples_ms, dtype=float)
    return {
        "mean": float(a.mean()),
        "p50": float(np.percentile(a, 50)),
        "p99": float(np.percentile(a, 99)),
        "max": float(a.max()),
        "n": int(a.size),
    }


@dataclass
class RunStats:
    """What the loop measured: latencies by stage, frame counts, drops and cues."""

    frames: int = 0
    wall_s: float = 0.0
    timings: dict[str, list[float]] = field(default_factory=lambda: defaultdict(list))
    cues: Counter = field(default_factory=Counter)
    source_dropped: int = 0
    attitude_rejected: int = 0
    frames_without_attitude: int = 0
    frames_failed: int = 0
    # "SIGINT", "SIGTERM", "max_frames", "pipeline_failed" or None (source ended)
    stopped_by: str | None = None
    error: str | None = None  # why a run that could not go on stopped
    warnings: list[str] = field(default_factory=list)

    def add(self, timings_ms: dict[str, float], cue: str) -> None:
        self.frames += 1
        for k, v in timings_ms.items():
            self.timings[k].append(float(v))
        self.cues[cue] += 1

    @property
    def fps(self) -> float:
        return self.frames / self.wall_s if self.wall_s > 0 else 0.0

    def summary(self, sink_drops: dict[str, int] | None = None) -> dict[str, Any]:
        """The JSON-able run summary."""
        return {
            "frames": self.frames,
            "wall_s": round(self.wall_s, 3),
            "fps": round(self.fps, 2),
            "latency_ms": {
                k: {s: round(v, 3) for s, v in latency_stats(vs).items()} for k, vs in self.timings.items()
            },
            "frames_dropped": {"source": self.source_dropped, "sinks": dict(sink_drops or {})},
            "cues_used": dict(self.cues),
            "attitude_rejected": self.attitude_rejected,
            "frames_without_attitude": self.frames_without_attitude,
            "frames_failed": self.frames_failed,
            "stopped_by": self.stopped_by,
            "error": self.error,
            "warnings": list(self.warnings),
        }


def format_summary_table(summary: dict[str, Any]) -> str:
    """Human-readable table of a summary dict (what ``eyeinsky run`` prints at the end)."""
    lines = [
        f"frames: {summary['frames']}   wall: {summary['wall_s']:.2f} s   fps: {summary['fps']:.1f}"
        + (f"   stopped by: {summary['stopped_by']}" if summary.get("stopped_by") else ""),
        f"{'stage':<16}{'mean ms':>10}{'p50 ms':>10}{'p99 ms':>10}{'max ms':>10}",
    ]
    for stage, st in summary["latency_ms"].items():
        lines.append(f"{stage:<16}{st['mean']:>10.2f}{st['p50']:>10.2f}{st['p99']:>10.2f}{st['max']:>10.2f}")
    drops = summary["frames_dropped"]
    sink_drops = ", ".join(f"{k} {v}" for k, v in drops["sinks"].items()) or "none"
    lines.append(f"frames dropped: source {drops['source']}; sinks: {sink_drops}")
    lines.append("cues used: " + (", ".join(f"{k} {v}" for k, v in summary["cues_used"].items()) or "none"))
    if summary.get("frames_failed"):
        lines.append(f"frames failed in the pipeline (skipped): {summary['frames_failed']}")
    if summary.get("attitude_rejected"):
        lines.append(f"attitude samples rejected: {summary['attitude_rejected']}")
    mav = summary.get("mavlink")
    if mav:
        rx, rej = mav["rx"], sum(mav["rejected"].values())
        refused = sum(mav["commands"]["refused"].values())
        lines.append(
            f"mavlink: rx ok {rx['ok']} bad {rx['bad']} foreign {rx['foreign']}; rejected {rej}; "
            f"reboots {mav['reboots']}; commands refused {refused}; attitude {mav['attitude_rate_hz']} Hz"
        )
    ev = summary.get("evaluation")
    if ev:
        keys = [k for k in ("HOTA", "DetA", "AssA", "IDF1", "MOTA", "IDSW", "Frag", "IDs") if k in ev]
        lines.append(
            "evaluation: "
            + "  ".join(f"{k} {ev[k]:.4g}" if isinstance(ev[k], float) else f"{k} {ev[k]}" for k in keys)
        )
    for w in summary.get("warnings", []):
        lines.append(f"warning: {w}")
    return "\n".join(lines)
