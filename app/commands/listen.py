"""``eyeinsky listen``: the ground-side Zenoh subscriber for what a vehicle publishes.

Prints (or records as JSONL) every sample under ``--key``, liveliness changes of the vehicles'
``alive`` tokens, and can query the queryables (``--query eyeinsky/uav1/tracks/latest``). With
``--validate`` each JSON payload is checked against its schema in ``schemas/``.

Only the endpoints given are used: by default a peer session that connects to
``tcp/127.0.0.1:7447`` (the vehicle's default listener), listens nowhere and does not scout by multicast.
"""

from __future__ import annotations

import argparse
import json
import queue
import sys
import time
from pathlib import Path
from typing import Any, TextIO

from app.commands.argtypes import number
from app.errors import ConfigError, InputError
from app.sinks.schemas import kind_of_key, validation_errors
from app.sinks.zenoh_config import check_endpoints, session_config

DEFAULT_CONNECT = "tcp/127.0.0.1:7447"
INBOX_SIZE = 1000  # samples waiting to be printed; more are dropped (and counted) rather than blocking zenoh


def sample_record(
    key: str, kind: str, encoding: str, payload: bytes | None, validate: bool
) -> dict[str, Any]:
    """One output line: key, kind, encoding, size, decoded JSON payload (or ``null`` for binary data)."""
    rec: dict[str, Any] = {
        "key": key,
        "kind": kind,
        "encoding": encoding,
        "received_unix": round(time.time(), 3),
        "bytes": 0 if payload is None else len(payload),
        "payload": None,
    }
    if payload is not None and encoding.startswith(("application/json", "text/json")):
        try:
            rec["payload"] = json.loads(payload)
        except ValueError as exc:
            rec["decode_error"] = str(exc)
    if validate:
        schema_kind = kind_of_key(key) if kind in ("put", "reply") else None
        if "decode_error" in rec:
            rec["errors"] = [rec["decode_error"]]
        elif schema_kind is not None:
            rec["errors"] = validation_errors(schema_kind, rec["payload"])
        if "errors" in rec:
            rec["valid"] = not rec["errors"]
    return rec


class _Output:
    """Writes records to stdout (unless quiet) and to the record file."""

    def __init__(self, record: str | None, quiet: bool) -> None:
        self.quiet = quiet
        self.file: TextIO | None = None
        self.invalid = 0
        if record:
            p = Path(record)
            if not p.parent.is_dir():
                raise InputError(f"--record {record}: directory {p.parent} does not exist")
            self.file = p.open("w")

    def emit(self, rec: dict[str, Any]) -> None:
        if rec.get("valid") is False:
            self.invalid += 1
            print(
                f"eyeinsky listen: {rec['key']}: invalid payload: {'; '.join(rec['errors'][:3])}",
                file=sys.stderr,
            )
        line = json.dumps(rec, separators=(",", ":"))
        if not self.quiet:
            print(line, flush=True)
        if self.file is not None:
            self.file.write(line + "\n")
            self.file.flush()

    def close(self) -> None:
        if self.file is not None:
            self.file.close()


def _open_session(args: argparse.Namespace):
    import zenoh

    connect = args.connect if args.connect is not None else ([] if args.listen else [DEFAULT_CONNECT])
    listen = args.listen or []
    try:
        check_endpoints(connect)
        check_endpoints(listen)
    except ValueError as exc:
        raise ConfigError(f"--connect/--listen: {exc}") from None
    try:
        return (
            zenoh.open(session_config(args.mode, connect, listen, args.multicast_scouting)),
            connect,
            listen,
        )
    except Exception as exc:
        from app.sinks.zenoh_sink import one_line_error

        raise ConfigError(
            f"cannot open zenoh session (mode={args.mode} connect={connect} listen={listen}): "
            f"{one_line_error(exc)}"
        ) from None


def _wait_connected(session, timeout: float) -> bool:
    """Wait until the session has a peer or router; declarations need a moment to arrive after that."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        info = session.info
        if info.peers_zid() or info.routers_zid():
            return True
        time.sleep(0.02)
    return False


def _query_all(session, args: argparse.Namespace, out: _Output) -> int:
    _wait_connected(session, args.query_timeout)
    rc = 0
    for selector in args.query:
        rc = max(rc, _query(session, selector, args, out))
    return rc


def _query(session, selector: str, args: argparse.Namespace, out: _Output) -> int:
    deadline = time.monotonic() + args.query_timeout
    n = 0
    # A queryable declared by a peer we have just met may not have reached us yet: ask again until
    # something answers or the time is up.
    while n == 0:
        left = deadline - time.monotonic()
        if left <= 0:
            break
        for reply in session.get(selector, timeout=min(left, 1.0)):
            if reply.ok is not None:
                s = reply.ok
                rec = sample_record(
                    str(s.key_expr), "reply", str(s.encoding), s.payload.to_bytes(), args.validate
                )
            else:
                e = reply.err
                rec = sample_record(selector, "reply_error", str(e.encoding), e.payload.to_bytes(), False)
            out.emit(rec)
            n += 1
        if n == 0:
            time.sleep(0.1)
    if n == 0:
        print(f"eyeinsky listen: no reply to {selector} within {args.query_timeout} s", file=sys.stderr)
        return 1
    return 1 if out.invalid else 0


def _listen(session, args: argparse.Namespace, out: _Output, connect: list[str]) -> int:
    inbox: queue.Queue = queue.Queue(maxsize=INBOX_SIZE)
    dropped = [0]

    def hand_over(item: tuple) -> None:  # zenoh thread: never block it, drop when we fall behind
        try:
            inbox.put_nowait(item)
        except queue.Full:
            dropped[0] += 1

    def on_sample(s) -> None:
        hand_over(("sample", str(s.key_expr), str(s.kind), str(s.encoding), s.payload.to_bytes()))

    def on_alive(s) -> None:
        hand_over(("alive", str(s.key_expr), str(s.kind), "", None))

    video_dir = Path(args.video_dir) if args.video_dir else None
    if video_dir is not None:
        video_dir.mkdir(parents=True, exist_ok=True)
    n_video = 0

    subs = [session.declare_subscriber(args.key, on_sample)]
    if not args.no_liveliness:
        subs.append(session.liveliness().declare_subscriber(args.key, on_alive, history=True))
    print(
        f"eyeinsky listen: subscribed to {args.key} ({args.mode}, connect={connect})",
        file=sys.stderr,
        flush=True,
    )
    deadline = None if args.timeout is None else time.monotonic() + args.timeout
    received = 0
    while args.count is None or received < args.count:
        wait = None if deadline is None else deadline - time.monotonic()
        if wait is not None and wait <= 0:
            break
        try:
            what, key, kind, encoding, payload = inbox.get(timeout=wait)
        except queue.Empty:
            break
        if what == "alive":
            out.emit(
                {
                    "key": key,
                    "kind": "alive" if kind.endswith("PUT") else "gone",
                    "received_unix": round(time.time(), 3),
                }
            )
            continue
        rec = sample_record(
            key, "put" if kind.endswith("PUT") else "delete", encoding, payload, args.validate
        )
        if video_dir is not None and encoding.startswith("image/jpeg") and payload:
            path = video_dir / f"{key.replace('/', '_')}_{n_video:06d}.jpg"
            path.write_bytes(payload)
            rec["file"] = str(path)
            n_video += 1
        out.emit(rec)
        received += 1
    for s in subs:
        s.undeclare()
    if dropped[0]:
        print(f"eyeinsky listen: fell behind, {dropped[0]} samples dropped", file=sys.stderr)
    if args.count is not None and received < args.count:
        print(
            f"eyeinsky listen: timeout after {args.timeout} s: received {received} of {args.count} samples",
            file=sys.stderr,
        )
        return 1
    return 1 if out.invalid else 0


def _check_key(flag: str, key: str) -> None:
    import zenoh

    try:
        zenoh.KeyExpr(key)
    except Exception as exc:
        from app.sinks.zenoh_sink import one_line_error

        raise ConfigError(f"{flag} {key!r}: not a zenoh key expression: {one_line_error(exc)}") from None


def _run(args: argparse.Namespace) -> int:
    if args.count is not None and args.count < 1:
        raise ConfigError("--count must be >= 1")
    for sel in args.query or []:
        _check_key("--query", sel.split("?")[0])
    _check_key("--key", args.key)
    out = _Output(args.record, args.quiet)
    session, connect, _ = _open_session(args)
    try:
        if args.query:
            return _query_all(session, args, out)
        return _listen(session, args, out, connect)
    finally:
        out.close()
        session.close()
        if out.invalid:
            print(f"eyeinsky listen: {out.invalid} invalid payload(s)", file=sys.stderr)


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``listen`` subcommand."""
    p = sub.add_parser("listen", help="ground side: print/record what a vehicle publishes on Zenoh")
    p.add_argument(
        "--key", default="eyeinsky/**", help="key expression to subscribe to (default eyeinsky/**)"
    )
    p.add_argument(
        "--connect",
        action="append",
        metavar="ENDPOINT",
        help=f"endpoint to connect to, repeatable (default {DEFAULT_CONNECT} unless --listen)",
    )
    p.add_argument("--listen", action="append", metavar="ENDPOINT", help="endpoint to listen on, repeatable")
    p.add_argument("--mode", choices=("peer", "client"), default="peer", help="zenoh session mode")
    p.add_argument(
        "--multicast-scouting", action="store_true", help="also discover peers by multicast (opt-in)"
    )
    p.add_argument("--record", metavar="FILE.jsonl", help="also write every record to this JSONL file")
    p.add_argument("--count", type=int, help="stop after N data samples")
    p.add_argument("--timeout", type=number(0, 1e7, lo_open=True), help="stop after this many seconds")
    p.add_argument("--validate", action="store_true", help="check JSON payloads against schemas/*.v1.json")
    p.add_argument(
        "--query",
        action="append",
        metavar="SELECTOR",
        help="query instead of subscribing (repeatable), e.g. eyeinsky/uav1/tracks/latest",
    )
    p.add_argument(
        "--query-timeout",
        type=number(0, 3600, lo_open=True),
        default=3.0,
        help="seconds to wait for replies (default 3)",
    )
    p.add_argument(
        "--no-liveliness", action="store_true", help="do not report alive tokens appearing/disappearing"
    )
    p.add_argument("--video-dir", metavar="DIR", help="save received JPEG frames into DIR")
    p.add_argument("-q", "--quiet", action="store_true", help="do not print records on stdout")
    p.set_defaults(func=_run)


def main(argv: list[str] | None = None) -> int:
    """``python -m app.commands.listen ...``: the same command without importing the whole CLI."""
    from app.errors import EyeInSkyError

    parser = argparse.ArgumentParser(prog="eyeinsky")
    register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["listen", *(sys.argv[1:] if argv is None else argv)])
    try:
        return int(args.func(args) or 0)
    except EyeInSkyError as exc:
        print(f"eyeinsky listen: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("eyeinsky listen: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
