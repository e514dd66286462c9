"""Load a shipped sim encoder (ONNX) back into a :class:`SimCropEncoder`, to fine-tune it further.

The exporter folds every BatchNorm into the convolution before it, so the ONNX file holds one weight
and one bias per convolution. The frozen front is the ImageNet backbone (never trained), so only the
tail's convolutions and the head are read back. Each folded convolution is unfolded against the
ImageNet BatchNorm it came from: the running statistics and scale stay ImageNet's (as in training,
where every BatchNorm keeps its statistics), the convolution's weight and the BatchNorm's shift take
what the file says. The result computes what the file computes (``max_abs_difference`` checks it).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
from torch import nn

from training.detector_from_onnx import onnx_weights
from training.sim_encoder_model import SimCropEncoder


def _conv_bn_pairs(model: SimCropEncoder) -> list[tuple[nn.Conv2d, nn.BatchNorm2d | None]]:
    """Every convolution of the backbone in forward order, with the BatchNorm that follows it."""
    b = model.backbone
    out: list[tuple[nn.Conv2d, nn.BatchNorm2d | None]] = [(b._conv_stem, b._bn0)]
    for blk in b._blocks:
        if blk.expand != 1:
            out.append((blk._expand_conv, blk._bn0))
        out.append((blk._depthwise_conv, blk._bn1))
        out.append((blk._project_conv, blk._bn2))
    out.append((b._conv_head, b._bn1))
    return out


@torch.no_grad()
def load_onnx_encoder(model: SimCropEncoder, path: str | Path) -> SimCropEncoder:
    """Set ``model``'s tail and head to those of the exported encoder at ``path`` (in place).

    Raises ValueError when the file's graph does not have ``model``'s shape.
    """
    path = Path(path)
    named, init = onnx_weights(path)
    convs = [(w, b) for _, w, b in named]
    pairs = _conv_bn_pairs(model)
    if len(convs) != len(pairs):
        raise ValueError(f"{path}: {len(convs)} convolutions, the encoder has {len(pairs)}")
    tail_convs = {id(c) for m in model.tail_modules() for c in m.modules() if isinstance(c, nn.Conv2d)}
    for (w, b), (conv, bn) in zip(convs, pairs, strict=True):
        if tuple(w.shape) != tuple(conv.weight.shape):
            raise ValueError(
                f"{path}: a convolution of shape {w.shape}, the encoder's is {tuple(conv.weight.shape)}"
            )
        if id(conv) not in tail_convs:
            continue
        if bn is None or b is None:
            raise ValueError(f"{path}: a tail convolution without its folded BatchNorm")
        # folded: w = w0 * g / s, b = beta - mean * g / s with s = sqrt(var + eps); keep g, mean, var.
        s = torch.sqrt(bn.running_var + bn.eps)
        k = (bn.weight / s).double()
        wt = torch.from_numpy(np.array(w)).double()
        conv.weight.copy_((wt / k.view(-1, 1, 1, 1)).float())
        bn.bias.copy_((torch.from_numpy(np.array(b)).double() + bn.running_mean.double() * k).float())
    head = model.head
    seq = isinstance(head, nn.Sequential)
    lin = [m for m in head.modules() if isinstance(m, nn.Linear)] if seq else [head]
    names = (
        [("head.0.weight", "head.0.bias"), ("head.3.weight", "head.3.bias")]
        if seq
        else [("head.weight", "head.bias")]
    )
    for layer, (wn, bn_) in zip(lin, names, strict=True):
        if wn not in init or tuple(init[wn].shape) != tuple(layer.weight.shape):
            raise ValueError(f"{path}: no head layer {wn} of shape {tuple(layer.weight.shape)}")
        layer.weight.copy_(torch.from_numpy(np.array(init[wn])))
        layer.bias.copy_(torch.from_numpy(np.array(init[bn_])))
    return model


def max_abs_difference(model: SimCropEncoder, path: str | Path, size: int = 96, n: int = 8) -> float:
    """Largest difference between ``model``'s embeddings and the ONNX file's on random crops."""
    import onnxruntime as ort

    x = torch.rand(n, 3, size, size, generator=torch.Generator().manual_seed(0))
    model.eval()
    with torch.no_grad():
        ref = model(x).numpy()
    sess = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    got = sess.run(None, {sess.get_inputs()[0].name: x.numpy()})[0]
    return float(np.abs(ref - got).max())
