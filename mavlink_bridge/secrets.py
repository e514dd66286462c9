"""Where the MAVLink signing key comes from: inline, a key file, or an environment variable.

A key in a YAML file tends to travel (copied configs, ``config.json`` in a run directory, the Zenoh
config queryable), so the key can instead live in a file only the service user reads
(``signing_key_file``) or in ``EYEINSKY_MAVLINK_SIGNING_KEY``. Whatever the origin, the value is a
``pydantic.SecretStr`` from then on: its repr and JSON dump are masked.
"""

from __future__ import annotations

import logging
import os
import stat
from pathlib import Path
from typing import Any

log = logging.getLogger(__name__)

ENV_SIGNING_KEY = "EYEINSKY_MAVLINK_SIGNING_KEY"


def read_key_file(path: str | Path) -> str:
    """The key in ``path`` (surrounding whitespace stripped).

    Raises:
        ValueError: the file is missing, unreadable or empty (the message names the path, never the key).
    """
    p = Path(path).expanduser()
    try:
        text = p.read_text(encoding="utf-8").strip()
        mode = p.stat().st_mode
    except OSError as exc:
        raise ValueError(f"signing_key_file {str(p)!r}: cannot read ({exc.strerror or exc})") from None
    except UnicodeDecodeError:
        raise ValueError(f"signing_key_file {str(p)!r}: not a text file") from None
    if not text:
        raise ValueError(f"signing_key_file {str(p)!r} is empty")
    if mode & (stat.S_IROTH | stat.S_IWOTH):
        # ssh refuses such a key; we only warn, a read-only image may not allow a chmod
        log.warning("signing_key_file %s is readable by every user (chmod 600 it)", p)
    return text


def resolve_signing_key(data: dict[str, Any], environ: dict[str, str] | None = None) -> dict[str, Any]:
    """``data`` (a raw ``mavlink`` section) with ``signing_key`` filled from the file or the environment.

    Precedence: an inline ``signing_key``, else ``signing_key_file``, else ``$EYEINSKY_MAVLINK_SIGNING_KEY``.
    Giving both an inline key and a file is an error (which one was meant is not knowable).
    """
    env = os.environ if environ is None else environ
    inline, path = data.get("signing_key"), data.get("signing_key_file")
    if inline is not None and path is not None:
        raise ValueError("signing_key and signing_key_file are both set: give one of them")
    if path is not None:
        return {**data, "signing_key": read_key_file(path)}
    if inline is None and env.get(ENV_SIGNING_KEY, "").strip():
        return {**data, "signing_key": env[ENV_SIGNING_KEY].strip()}
    return data
