#!/usr/bin/env bash
# Check the companion against ArduPilot SITL and print a pass/fail table (docs/SITL.md).
#   scripts/sitl_check.sh PATH/TO/ardupilot/build/sitl/bin/arducopter [--defaults FILE]
#   scripts/sitl_check.sh --fake        # the same checks against the fake autopilot
# Everything runs in its own network namespace (unshare -rn), on loopback only; not part of the
# default tests. PYTHON selects the interpreter (default: the repo's .venv, else python3).
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
py="${PYTHON:-$repo/.venv/bin/python}"
[ -x "$py" ] || py="$(command -v python3)"
if [ $# -lt 1 ] || [ "$1" = "-h" ] || [ "$1" = "--help" ]; then
    sed -n '2,6p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'
    exit 2
fi
if [ "$1" != "--fake" ]; then
    [ -x "$1" ] || { echo "sitl_check: $1 is not an executable arducopter" >&2; exit 2; }
    set -- "$(cd "$(dirname "$1")" && pwd)/$(basename "$1")" "${@:2}"
fi
command -v unshare >/dev/null || { echo "sitl_check: needs unshare (util-linux)" >&2; exit 2; }
work="$(mktemp -d "${TMPDIR:-/tmp}/sitl_check.XXXXXX")"
echo "sitl_check: logs and the run in $work"
# shellcheck disable=SC2016  # expanded by the inner shell
exec unshare -rn bash -c '
    set -e
    if command -v ip >/dev/null; then ip link set lo up; else ifconfig lo up; fi
    repo="$1"; py="$2"; work="$3"; shift 3
    cd "$repo"
    PYTHONPATH="$repo" exec "$py" scripts/sitl_check.py --work "$work" "$@"
' sitl_check "$repo" "$py" "$work" "$@"
