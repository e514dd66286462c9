"""The ``eyeinsky`` command line: one subcommand per module in ``app/commands``."""

from __future__ import annotations

import argparse
import importlib
import logging
import sys

from app.errors import EyeInSkyError
from common.redaction import install_log_redaction, redact_text

# Subcommand modules; each exposes ``register(subparsers)`` and sets ``func`` on its parser.
COMMAND_MODULES = (
    "app.commands.run",
    "app.commands.sim",
    "app.commands.eval",
    "app.commands.bench",
    "app.commands.train",
    "app.commands.listen",
    "app.commands.data",
)


def build_parser() -> argparse.ArgumentParser:
    """Build the top-level parser with every available subcommand."""
    parser = argparse.ArgumentParser(
        prog="eyeinsky",
        description="Eye in the Sky: detect, track and classify airborne objects from a UAV.",
    )
    parser.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name != name:  # a real missing dependency inside the module: surface it
                raise
            continue
        module.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``eyeinsky`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=logging.DEBUG if args.verbose else logging.INFO,
        format="%(asctime)s %(levelname)s %(name)s: %(message)s",
    )
    install_log_redaction()  # a camera URL's password never reaches the log
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except EyeInSkyError as exc:
        print(f"eyeinsky {args.command}: error: {redact_text(str(exc))}", file=sys.stderr)
        return 1
    except OSError as exc:
        # What reaches here is the file system refusing (an --out that is a file, a read-only or
        # full disk): one line naming the path, not a stack trace from deep inside a writer.
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"eyeinsky {args.command}: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"eyeinsky {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
