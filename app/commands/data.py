"""``eyeinsky data split|to-mot``: the real clips' train/val split and their MOTChallenge ground truth."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from app.commands.argtypes import number
from app.errors import InputError


def _clips(args: argparse.Namespace):
    from evaluation import real_footage as rf

    clips = rf.read_manifest(Path(args.root) if args.root else None)
    if args.sensor != "all":
        clips = [c for c in clips if c.sensor == args.sensor]
    if not clips:
        raise InputError(f"{args.root or rf.default_root()}: no clips for sensor {args.sensor}")
    train, val = rf.split_clips(clips, val_fraction=args.val_fraction)
    return train, val


def _split(args: argparse.Namespace) -> int:
    train, val = _clips(args)
    counts: dict[tuple[str, str], list[int]] = {}
    for k, group in enumerate((train, val)):
        for c in group:
            counts.setdefault((c.sensor, c.cls), [0, 0])[k] += 1
    print(f"{'sensor':6} {'class':10} {'train':>5} {'val':>5}")
    for (sensor, cls), (n_tr, n_val) in sorted(counts.items()):
        print(f"{sensor:6} {cls:10} {n_tr:5d} {n_val:5d}")
    print(f"{'total':17} {len(train):5d} {len(val):5d}")
    if args.list:
        for c in val:
            print(f"val {c.name}")
    if args.out:
        out = Path(args.out)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(
            json.dumps(
                {
                    "val_fraction": args.val_fraction,
                    "sensor": args.sensor,
                    "train": [c.name for c in train],
                    "val": [c.name for c in val],
                },
                indent=1,
            )
        )
        print(f"split written to {out}")
    return 0


def _to_mot(args: argparse.Namespace) -> int:
    from evaluation.io import write_mot_gt
    from evaluation.real_clips import clip_sequence

    train, val = _clips(args)
    clips = {"train": train, "val": val, "all": train + val}[args.split]
    clips = sorted(clips, key=lambda c: c.name)[: args.limit or None]
    val_set = set(val)
    out = Path(args.out)
    n_boxes = n_ids = 0
    for clip in clips:
        split = "val" if clip in val_set else "train"
        seq = clip_sequence(clip, split, max_gap=args.max_gap, max_jump=args.max_jump)
        write_mot_gt(seq, out / clip.name, width=clip.width, height=clip.height, fps=clip.fps)
        (out / clip.name / "gt.json").write_text(json.dumps({"meta": seq.meta}, indent=1))
        n_boxes += len(seq.boxes)
        n_ids += len(seq.track_ids)
    print(
        f"{len(clips)} clip(s) ({args.split}, {args.sensor}) -> {out}: "
        f"{n_boxes} boxes, {n_ids} derived track ids"
    )
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``data`` subcommand."""
    p = sub.add_parser("data", help="real-footage dataset tools (train/val split, MOT ground truth)")
    dsub = p.add_subparsers(dest="data_command", metavar="ACTION", required=True)

    def common(q: argparse.ArgumentParser) -> None:
        q.add_argument("--root", help="dataset root (default: $EYEINSKY_REAL_DATA or ../shared/datasets/...)")
        q.add_argument("--sensor", choices=("IR", "RGB", "all"), default="all", help="which sensor's clips")
        q.add_argument(
            "--val-fraction",
            type=number(0, 1, lo_open=True),
            default=0.2,
            help="validation share per sensor/class",
        )

    s = dsub.add_parser("split", help="print (and optionally write) the reproducible train/val clip split")
    common(s)
    s.add_argument("--out", help="write the split as JSON to this file")
    s.add_argument("--list", action="store_true", help="also list the validation clips")
    s.set_defaults(func=_split)

    m = dsub.add_parser(
        "to-mot", help="write clips as DIR/<clip>/gt/gt.txt + seqinfo.ini with derived track ids"
    )
    common(m)
    m.add_argument("--out", required=True, help="output folder")
    m.add_argument(
        "--split", choices=("train", "val", "all"), default="val", help="which clips (default val)"
    )
    m.add_argument(
        "--limit", type=number(0, integer=True), default=0, help="at most this many clips (0: all)"
    )
    m.add_argument(
        "--max-gap",
        type=number(1, 10_000, integer=True),
        default=5,
        help="track linking: frames a track may be unseen",
    )
    m.add_argument(
        "--max-jump",
        type=number(0, 1000, lo_open=True),
        default=2.0,
        help="track linking: max centre jump in box diagonals",
    )
    m.set_defaults(func=_to_mot)
