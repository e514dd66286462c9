"""Whether this CPU has 8-bit dot-product instructions, which decide whether an int8 model pays.

onnxruntime's uint8 x int8 convolutions run on VNNI / AMX (x86) or the dot-product extension (Arm).
Without them x86 falls back to a 16-bit multiply-add whose pairwise sums saturate, so the same int8
model scores differently, and worse: on a Xeon without VNNI the shipped simulator detector in int8
scored clearly below its fp32 twin on the thermal suite (docs/decisions.md, "Precision measurements
moved from the code").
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


# Which precision each shipped model runs in, per camera and CPU kind, is data beside the models:
# ``precision.json`` in the model's folder maps the fp32 file's stem and the modality to the precision
# for a CPU with int8 dot-product instructions ("dot") and without ("no_dot"), with the measurements
# behind each choice: int8 only where it was as accurate as fp32 (F1 within 0.005) and faster.
PRECISION_FILE = "precision.json"
INT8_SUFFIX = "_int8.onnx"
# Each precision a table may name and the suffix of its file beside the fp32 ``NAME.onnx``. "int8_rr"
# is an int8 twin with 7-bit (reduced-range) weights: a CPU without dot-product instructions sums two
# 8-bit products in 16 bits, which full-range weights can overflow and 7-bit ones cannot
# (training/onnx_quantize.py).
TWIN_SUFFIXES = {"fp32": ".onnx", "int8": INT8_SUFFIX, "int8_rr": "_rr" + INT8_SUFFIX}


def fp32_stem(path: Path) -> str:
    """``eyeinsky_det`` for ``eyeinsky_det.onnx``, ``eyeinsky_det_int8.onnx`` and
    ``eyeinsky_det_rr_int8.onnx`` alike."""
    name = path.name
    for suffix in sorted(TWIN_SUFFIXES.values(), key=len, reverse=True):
        if suffix != ".onnx" and name.endswith(suffix):
            return name[: -len(suffix)]
    return path.stem


def twin_path(path: Path, precision: str) -> Path:
    """The file of the ``precision`` twin of ``path``'s model, beside it (it may not exist)."""
    return path.with_name(fp32_stem(path) + TWIN_SUFFIXES[precision])


def precision_table(folder: Path) -> dict:
    """The ``precision.json`` of a model folder ({} when there is none or it is unreadable)."""
    import json

    try:
        data = json.loads((folder / PRECISION_FILE).read_text())
    except (OSError, ValueError):
        return {}
    return data if isinstance(data, dict) else {}


def chosen_precision(path: Path, modality: str, int8_dot: bool | None) -> str | None:
    """A precision of ``TWIN_SUFFIXES`` (``"int8"``, ``"int8_rr"``, ``"fp32"``) for ``path``'s model
    on ``modality`` on this CPU kind, None when the table does not say (unknown CPU, or a model it
    does not list)."""
    if int8_dot is None:
        return None
    entry = precision_table(path.parent).get(fp32_stem(path), {}).get(modality)
    if not isinstance(entry, dict):
        return None
    want = entry.get("dot" if int8_dot else "no_dot")
    return want if want in TWIN_SUFFIXES else None


def pick_model(path: Path, modality: str, int8_dot: bool | None) -> Path:
    """The twin of ``path`` (fp32, int8, int8_rr) that ``precision.json`` chooses for this CPU, when it
    exists; ``path`` itself when the table does not say or the twin is not there."""
    want = chosen_precision(path, modality, int8_dot)
    if want is None:
        return path
    twin = twin_path(path, want)
    return twin if twin.is_file() else path
