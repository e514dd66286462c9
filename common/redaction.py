"""Mask secrets in anything the run writes or serves: config.json, --print-config, Zenoh, summaries.

A value is a secret when its key names one (``signing_key``, ``password``, ``token``, ...), or when
it is the password part of a URL (``rtsp://user:PASS@camera``). Secrets become ``"***"``; a key
that is not set (``null``) stays ``null`` so the dump still says whether signing is on.
"""

from __future__ import annotations

import logging
import re
from typing import Any

MASK = "***"
# Keys whose value is a secret. ``*_file`` keys hold paths, and ``key_prefix`` is a Zenoh key expression.
_SECRET_KEY = re.compile(
    r"(^|_)(password|passwd|passphrase|secret|token|signing_key|private_key|api_key|psk)$", re.I
)
# scheme://user:password@host -> scheme://user:***@host
_URL_PASSWORD = re.compile(r"(?P<head>[A-Za-z][A-Za-z0-9+.-]*://[^/@\s:]*:)[^/@\s]+@")


def is_secret_key(key: str) -> bool:
    """True when a config key's value is a secret."""
    return bool(_SECRET_KEY.search(key))


def redact_text(text: str) -> str:
    """``text`` with URL passwords masked."""
    return _URL_PASSWORD.sub(lambda m: f"{m.group('head')}{MASK}@", text)


def redact(obj: Any) -> Any:
    """A deep copy of a JSON-able value with every secret masked (see the module docstring)."""
    if isinstance(obj, dict):
        return {k: (MASK if v is not None and is_secret_key(str(k)) else redact(v)) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [redact(v) for v in obj]
    if isinstance(obj, str):
        return redact_text(obj)
    return obj


class RedactingFilter(logging.Filter):
    """A logging filter that masks URL passwords in every record (a camera URL in a warning)."""

    def filter(self, record: logging.LogRecord) -> bool:
        msg = record.getMessage()
        clean = redact_text(msg)
        if clean != msg:
            record.msg, record.args = clean, ()
        return True


def install_log_redaction(logger: logging.Logger | None = None) -> None:
    """Add :class:`RedactingFilter` to every handler of ``logger`` (default: the root logger)."""
    for h in (logger or logging.getLogger()).handlers:
        if not any(isinstance(f, RedactingFilter) for f in h.filters):
            h.addFilter(RedactingFilter())
