"""``eyeinsky train detector|classifier|distill``: resumable training jobs (needs the ``train`` extra)."""

from __future__ import annotations

import argparse
import importlib

from app.errors import ConfigError

# Each trainer module exposes ``run(config_path: str | None, resume: bool, out_dir: str | None) -> int``.
TRAINERS = {
    "detector": ("training.detector_train", "configs/train/detector.yaml"),
    "classifier": ("training.classifier_train", "configs/train/classifier.yaml"),
    "distill": ("training.distill_train", "configs/train/distill_flip.yaml"),
    "classifier_sim": ("training.sim_encoder_train", "configs/train/classifier_sim.yaml"),
}


def _run(args: argparse.Namespace) -> int:
    module_name, default_cfg = TRAINERS[args.what]
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        if exc.name in ("torch", "peft"):
            msg = f"training needs the train extra: pip install -e '.[train]' ({exc.name} missing)"
            raise ConfigError(msg) from None
        raise
    return int(module.run(args.config or default_cfg, resume=not args.fresh, out_dir=args.out) or 0)


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``train`` subcommand."""
    p = sub.add_parser("train", help="train the detector, the RGB classifier (LoRA) or the IR student")
    p.add_argument("what", choices=sorted(TRAINERS), help="which model to train")
    p.add_argument("--config", help="training YAML (default: configs/train/<what>.yaml)")
    p.add_argument("--out", help="work directory for checkpoints and logs (default from the config)")
    p.add_argument("--fresh", action="store_true", help="ignore existing checkpoints instead of resuming")
    p.set_defaults(func=_run)
