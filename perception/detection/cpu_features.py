"""Whether this CPU has 8-bit dot-product instructions, which decide whether an int8 model pays.

onnxruntime's uint8 x int8 convolutions run on VNNI / AMX (x86) or the dot-product extension (Arm).
Without them x86 falls back to a 16-bit multiply-add whose pairwise sums saturate, so the same int8
model scores differently, and worse: on a Skylake-class Xeon without VNNI the shipped simulator
detector in int8 lost the thermal suite 50.91 -> 47.75 HOTA against its fp32 twin (docs/RESULTS.md,
"The same code on a second machine").
"""

from __future__ import annotations

from pathlib import Path

# /proc/cpuinfo flag names and what to call them: x86 VNNI (AVX-512 or AVX), AMX int8; Arm's
# dot-product extension.
INT8_DOT_FLAGS = {"avx512_vnni": "VNNI", "avx_vnni": "AVX-VNNI", "amx_int8": "AMX", "asimddp": "dotprod"}


def cpu_flags(cpuinfo: str) -> set[str]:
    """The feature flags of the first processor in a /proc/cpuinfo text (x86 ``flags``, Arm ``Features``)."""
    for line in cpuinfo.splitlines():
        key, sep, value = line.partition(":")
        if sep and key.strip().lower() in ("flags", "features"):
            return set(value.split())
    return set()


def has_int8_dot_product(cpuinfo_path: str | Path = "/proc/cpuinfo") -> bool | None:
    """True when the CPU has 8-bit dot-product instructions, False when it lacks them, None when that
    cannot be told (no readable /proc/cpuinfo, as on macOS, or no flags line in it)."""
    try:
        flags = cpu_flags(Path(cpuinfo_path).read_text(errors="replace"))
    except OSError:
        return None
    return bool(flags & INT8_DOT_FLAGS.keys()) if flags else None
