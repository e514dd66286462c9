"""Run a test's network part in its own network namespace (``unshare -rn``), loopback only.

Inside a fresh namespace nothing else listens, so fixed ports are free and a flood cannot reach (or
be disturbed by) other processes on the host. Where unprivileged user namespaces are not allowed
(some CI containers), the command runs in the host namespace instead: the scripts only bind
127.0.0.1 on ephemeral ports, so they stay correct there, just less isolated.
"""

from __future__ import annotations

import functools
import os
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


@functools.cache
def netns_available() -> bool:
    """True when ``unshare -rn`` works here and can bring loopback up."""
    try:
        r = subprocess.run(
            ["unshare", "-rn", "sh", "-c", "ip link set lo up"], capture_output=True, timeout=10
        )
    except (OSError, subprocess.TimeoutExpired):
        return False
    return r.returncode == 0


@functools.cache
def mountns_available() -> bool:
    """True when ``unshare -rm`` can mount a tmpfs (the full-disk tests)."""
    try:
        r = subprocess.run(
            [
                "unshare",
                "-rm",
                "sh",
                "-c",
                "mount -t tmpfs -o size=64k tmpfs /mnt || mount -t tmpfs tmpfs /tmp",
            ],
            capture_output=True,
            timeout=10,
        )
    except (OSError, subprocess.TimeoutExpired):
        return False
    return r.returncode == 0


def isolated_argv(argv: Sequence[str]) -> list[str]:
    """``argv`` wrapped to run in a new network namespace with only ``lo`` up (or as is, see above)."""
    if not netns_available():
        return list(argv)
    return ["unshare", "-rn", "sh", "-c", 'ip link set lo up && exec "$@"', "sh", *argv]


def run_python_isolated(
    script: str | Path, *args: str, timeout: float = 60.0, env: dict[str, str] | None = None
) -> subprocess.CompletedProcess[str]:
    """Run ``python script args...`` in its own network namespace, repository on ``PYTHONPATH``."""
    full_env = {**os.environ, "PYTHONPATH": str(REPO), **(env or {})}
    return subprocess.run(
        isolated_argv([sys.executable, str(script), *args]),
        capture_output=True,
        text=True,
        timeout=timeout,
        env=full_env,
        cwd=str(REPO),
    )


_INSIDE = "EYEINSKY_TEST_IN_NETNS"


def in_own_netns(test_fn):
    """Decorator: run this pytest test again in a child pytest inside a new network namespace.

    The outer call only starts ``pytest FILE::NAME`` under :func:`isolated_argv` and fails with the
    child's output when the child fails; the body runs in the child. Fixtures such as ``tmp_path``
    work as usual (the child makes its own). Parametrised tests are not supported.
    """
    import inspect

    @functools.wraps(test_fn)
    def wrapper(*args, **kwargs):
        if os.environ.get(_INSIDE) == "1" or not netns_available():
            return test_fn(*args, **kwargs)
        node = f"{inspect.getsourcefile(test_fn)}::{test_fn.__name__}"
        r = subprocess.run(
            isolated_argv([sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", node]),
            capture_output=True,
            text=True,
            timeout=240,
            env={**os.environ, _INSIDE: "1", "PYTHONPATH": str(REPO)},
            cwd=str(REPO),
        )
        assert r.returncode == 0, (
            f"{node} failed in its network namespace:\n{r.stdout[-6000:]}\n{r.stderr[-2000:]}"
        )

    return wrapper
