"""The simulated camera's crop encoder: EfficientNet-Lite0, a frozen front, an optionally trained tail.

The front (stem and the first MBConv blocks) keeps its ImageNet weights and is run once per crop;
its output is cached (``front_features``). What trains is the tail (the last ``tail_blocks`` MBConv
blocks and the 1x1 head convolution, or nothing when ``tail_blocks`` is 0) and the embedding head.
With ``tail_blocks`` 0 the cache holds the pooled 1280-d features and only the head trains, as
before; with a tail the cache holds the feature map that enters the first trained block (6 x 6 x 112
for the last two stages at 96 px), so the trained layers can learn features the ImageNet backbone
does not have (a thermal helicopter's warm blob against a drone's).
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import torch
from torch import nn

log = logging.getLogger(__name__)


class SimCropEncoder(nn.Module):
    """EfficientNet-Lite0 with a trainable tail and an embedding head: RGB [0, 1] crops
    (N x 3 x S x S) -> L2-normalised embeddings (N x dim)."""

    def __init__(self, dim: int = 128, hidden: int = 256, dropout: float = 0.2, tail_blocks: int = 0) -> None:
        super().__init__()
        from training.models.efficientnet_lite import HEAD_CHANNELS, build_lite0

        self.backbone = build_lite0(pretrained=True).eval()
        n_blocks = len(self.backbone._blocks)
        if not 0 <= tail_blocks <= n_blocks:
            raise ValueError(f"tail_blocks must be in 0..{n_blocks}, got {tail_blocks}")
        self.tail_blocks = tail_blocks
        self.split = n_blocks - tail_blocks
        for p in self.backbone.parameters():
            p.requires_grad_(False)
        for p in self.tail_parameters():
            p.requires_grad_(True)
        if hidden:
            self.head = nn.Sequential(
                nn.Linear(HEAD_CHANNELS, hidden),
                nn.ReLU(),
                nn.Dropout(dropout),
                nn.Linear(hidden, dim),
            )
        else:
            self.head = nn.Linear(HEAD_CHANNELS, dim)

    def tail_modules(self) -> list[nn.Module]:
        """The backbone modules that train (none without a tail)."""
        b = self.backbone
        if not self.tail_blocks:
            return []
        return [*b._blocks[self.split :], b._conv_head, b._bn1]

    def tail_parameters(self) -> list[nn.Parameter]:
        return [p for m in self.tail_modules() for p in m.parameters()]

    def train(self, mode: bool = True) -> SimCropEncoder:
        """Train mode for the head and the tail's weights, but every BatchNorm keeps its ImageNet
        running statistics: RGB and thermal batches differ too much for batch statistics to be a
        good estimate of either, and the runtime sees one crop at a time."""
        super().train(mode)
        self.backbone.eval()
        return self

    def front(self, x: torch.Tensor) -> torch.Tensor:
        """The frozen part's output (cacheable): the pooled 1280-d features without a tail, else
        the feature map entering the first trained block."""
        from training.models.efficientnet_lite import normalize_input

        b = self.backbone
        y = b.act(b._bn0(b._conv_stem(normalize_input(x))))
        for block in b._blocks[: self.split]:
            y = block(y)
        return y if self.tail_blocks else self._pool(y)

    def _pool(self, y: torch.Tensor) -> torch.Tensor:
        b = self.backbone
        return b.act(b._bn1(b._conv_head(y))).mean(dim=(2, 3))

    def embed_front(self, f: torch.Tensor) -> torch.Tensor:
        """Embeddings from the front's output (cached features)."""
        if self.tail_blocks:
            for block in self.backbone._blocks[self.split :]:
                f = block(f)
            f = self._pool(f)
        return nn.functional.normalize(self.head(f), dim=1)

    # The name the head-only trainer and its tests use for the front of a tail-less encoder.
    pooled = front
    embed_pooled = embed_front

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.embed_front(self.front(x))


@torch.no_grad()
def front_features(
    model: SimCropEncoder, images: np.ndarray, path: Path, batch: int = 128, flip: bool = False
) -> torch.Tensor:
    """Front outputs of ``images`` (BGR uint8; mirrored when ``flip``), float16, cached in ``path``
    and resumed batch by batch (a ``.part.pt`` beside it holds what is done)."""
    from training.classifier_common import images_to_tensor

    part = path.with_name(path.stem + ".part.pt")
    if path.is_file():
        feats = torch.load(path, weights_only=True)
        if len(feats) == len(images):
            return feats
        log.info("%s: %d features for %d crops, rebuilt", path.name, len(feats), len(images))
    done: list[torch.Tensor] = [torch.load(part, weights_only=True)] if part.is_file() else []
    n = sum(len(d) for d in done)
    if n > len(images):
        done, n = [], 0
    model.eval()
    for i in range(n, len(images), batch):
        x = images_to_tensor(images[i : i + batch])
        done.append(model.front(x.flip(-1) if flip else x).half())
        tmp = part.with_suffix(".tmp")
        torch.save(torch.cat(done), tmp)
        tmp.replace(part)
        log.info("%s: %d/%d", path.name, min(i + batch, len(images)), len(images))
    if done:
        feats = torch.cat(done)
    else:
        with torch.no_grad():
            shape = model.front(torch.zeros(1, 3, images.shape[1], images.shape[2])).shape[1:]
        feats = torch.zeros(0, *shape, dtype=torch.float16)
    tmp = path.with_suffix(".tmp")
    torch.save(feats, tmp)
    tmp.replace(path)
    part.unlink(missing_ok=True)
    return feats
