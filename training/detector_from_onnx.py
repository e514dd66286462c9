"""Warm start: rebuild a torch ``CenterDetector`` from an exported detector ONNX.

The export folds every BatchNorm into the Conv before it, so the ONNX holds one weight and one bias per
Conv (``onnx::Conv_N`` initializers for the folded ones, ``lat*/out_*`` names for the plain ones), in the
order the forward pass runs them. This module copies them, in that order, into a fresh model: a Conv
followed by a BatchNorm gets the folded weight, and its BatchNorm becomes an affine identity whose
shift is the folded bias (mean 0, variance 1 - eps, scale 1). The model's structure and state-dict keys
stay those of ``CenterDetector``, so the trainer and the exporter treat it as any checkpoint. Its
BatchNorms must stay in eval mode while it is fine-tuned (``train_mode(model, frozen_bn=True)``):
batch statistics would undo the identity.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import onnx
import torch
from onnx import numpy_helper
from torch import nn

from training.detector_model import CenterDetector

ConvParams = list[tuple[str, np.ndarray, np.ndarray | None]]


def onnx_weights(path: str | Path) -> tuple[ConvParams, dict[str, np.ndarray]]:
    """(node name, weight, bias or None) of each Conv node in graph order, and every initializer by name."""
    model = onnx.load(str(path))
    inits = {i.name: numpy_helper.to_array(i) for i in model.graph.initializer}
    out = []
    for node in model.graph.node:
        if node.op_type != "Conv":
            continue
        w = inits.get(node.input[1])
        if w is None:
            raise ValueError(f"{path}: Conv {node.name} has no weight initializer (not an exported model)")
        b = inits.get(node.input[2]) if len(node.input) > 2 and node.input[2] else None
        out.append((node.name, w, b))
    return out, inits


def _forward_order(model: nn.Module, size: int = 64) -> list[nn.Module]:
    """Conv2d and BatchNorm2d modules in the order one forward pass calls them."""
    order: list[nn.Module] = []
    hooks = [
        m.register_forward_hook(lambda mod, _i, _o: order.append(mod))
        for m in model.modules()
        if isinstance(m, nn.Conv2d | nn.BatchNorm2d)
    ]
    was_training = model.training
    model.eval()
    with torch.no_grad():
        model.raw(torch.zeros(1, 3, size, size))
    model.train(was_training)
    for h in hooks:
        h.remove()
    return order


def detector_from_onnx(path: str | Path, **model_kwargs) -> CenterDetector:
    """A ``CenterDetector`` whose eval-mode output equals the ONNX file's (float32 rounding aside)."""
    model = CenterDetector(pretrained=False, **model_kwargs)
    params, _ = onnx_weights(path)
    order = _forward_order(model)
    convs = [(i, m) for i, m in enumerate(order) if isinstance(m, nn.Conv2d)]
    if len(convs) != len(params):
        raise ValueError(
            f"{path}: {len(params)} Conv nodes, the model has {len(convs)} (another architecture?)"
        )
    with torch.no_grad():
        for (i, conv), (name, w, b) in zip(convs, params, strict=True):
            if tuple(conv.weight.shape) != w.shape:
                raise ValueError(
                    f"{path}: Conv {name} weight {w.shape} does not fit {tuple(conv.weight.shape)}"
                )
            bias = torch.from_numpy(b.copy()) if b is not None else torch.zeros(w.shape[0])
            conv.weight.copy_(torch.from_numpy(w.copy()))
            bn = order[i + 1] if i + 1 < len(order) and isinstance(order[i + 1], nn.BatchNorm2d) else None
            if bn is not None:
                if conv.bias is not None:
                    conv.bias.zero_()
                bn.weight.fill_(1.0)
                bn.bias.copy_(bias)
                bn.running_mean.zero_()
                bn.running_var.fill_(1.0 - bn.eps)
            elif conv.bias is not None:
                conv.bias.copy_(bias)
            elif b is not None and np.any(b != 0):
                raise ValueError(f"{path}: Conv {name} has a bias the model has no place for")
    model.eval()
    return model
