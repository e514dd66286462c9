"""Configuration profiles: named overlays in ``configs/profiles/`` applied over ``configs/default.yaml``.

``configs/default.yaml`` is the configuration of a real camera. A simulated source (``sim:...``)
needs other detector settings (the simulator's model, full-resolution input, raw boxes refined to
the visible extent), so it applies the ``sim`` profile by itself; ``--profile NAME`` picks one
explicitly. A user's ``--config`` file and the command-line flags still go over the profile.
"""

from __future__ import annotations

from pathlib import Path

from app.errors import ConfigError

PROFILES_DIR = Path(__file__).resolve().parents[1] / "configs" / "profiles"
REAL_PROFILE = "real"  # configs/default.yaml as it is (its overlay file is empty)
SIM_PROFILE = "sim"
SIM_PREFIX = "sim:"


def available_profiles(profiles_dir: Path = PROFILES_DIR) -> list[str]:
    """Names of the profiles shipped in ``profiles_dir`` (one ``NAME.yaml`` each)."""
    return sorted(p.stem for p in profiles_dir.glob("*.yaml"))


def choose_profile(explicit: str | None, source_spec: object) -> tuple[str, str]:
    """``(name, reason)``: ``explicit`` when given, else ``sim`` for a ``sim:`` source, else ``real``."""
    if explicit is not None:
        return explicit, "chosen with --profile"
    if isinstance(source_spec, str) and source_spec.strip().startswith(SIM_PREFIX):
        return SIM_PROFILE, f"source {source_spec.strip()!r} is simulated"
    return REAL_PROFILE, "source is a camera, video or stream (not sim:)"


def profile_path(name: str, profiles_dir: Path = PROFILES_DIR) -> Path:
    """The overlay file of profile ``name``; a :class:`ConfigError` listing the known ones otherwise."""
    path = profiles_dir / f"{name}.yaml"
    if not name or "/" in name or "\\" in name or not path.is_file():
        known = ", ".join(available_profiles(profiles_dir)) or "none"
        raise ConfigError(f"--profile {name!r}: no such profile (known: {known}; files in {profiles_dir})")
    return path
