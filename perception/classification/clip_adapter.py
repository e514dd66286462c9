"""CLIP plug-in path (thesis method): open_clip ViT-B-32 from a user's checkpoint, LoRA on
``attn.out_proj`` and ``mlp.c_proj`` of the visual transformer, visual prototypes.

open_clip needs torchvision, which does not import next to the pinned training torch, so this module
imports open_clip lazily and runs in the separate plug-in environment (``make test-plugins``).
Nothing here downloads weights: ``pretrained`` must be a local file or None (random init).

LoRA is applied as a weight parametrisation (``W + B A * alpha / r``) rather than by wrapping the
layer, because ``nn.MultiheadAttention`` reads ``out_proj.weight`` directly instead of calling the
module; a wrapped ``out_proj`` would silently be ignored in the forward pass.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from pathlib import Path

import numpy as np
import torch
import torch.nn.utils.parametrize as parametrize
from torch import nn

from common.errors import InputError
from perception.classification.prototypes import build_prototypes

CLIP_MEAN = (0.48145466, 0.4578275, 0.40821073)
CLIP_STD = (0.26862954, 0.26130258, 0.27577711)
LORA_TARGETS = ("attn.out_proj", "mlp.c_proj")


class LoRAWeight(nn.Module):
    """Low-rank update of a Linear weight: ``W + (B @ A) * alpha / r`` (B starts at zero)."""

    def __init__(self, out_features: int, in_features: int, r: int = 8, alpha: float = 32.0) -> None:
        super().__init__()
        self.lora_A = nn.Parameter(torch.empty(r, in_features))
        self.lora_B = nn.Parameter(torch.zeros(out_features, r))
        nn.init.kaiming_uniform_(self.lora_A, a=math.sqrt(5))
        self.scale = alpha / r

    def forward(self, weight: torch.Tensor) -> torch.Tensor:
        return weight + (self.lora_B @ self.lora_A) * self.scale


def add_lora(
    module: nn.Module, targets: Iterable[str] = LORA_TARGETS, r: int = 8, alpha: float = 32.0
) -> list[nn.Parameter]:
    """Freeze ``module`` and add LoRA to every Linear whose name ends with one of ``targets``.

    Returns the new trainable LoRA parameters.
    """
    targets = tuple(targets)
    for p in module.parameters():
        p.requires_grad_(False)
    params: list[nn.Parameter] = []
    for name, sub in list(module.named_modules()):
        if isinstance(sub, nn.Linear) and name.endswith(targets) and not parametrize.is_parametrized(sub):
            lora = LoRAWeight(sub.out_features, sub.in_features, r, alpha)
            parametrize.register_parametrization(sub, "weight", lora)
            params += [lora.lora_A, lora.lora_B]
    if not params:
        raise ValueError(f"no Linear layer matches LoRA targets {targets}")
    return params


def merge_lora(module: nn.Module) -> nn.Module:
    """Fold every LoRA update into its weight and remove the parametrisation (in place)."""
    for sub in module.modules():
        if parametrize.is_parametrized(sub, "weight"):
            parametrize.remove_parametrizations(sub, "weight", leave_parametrized=True)
    return module


def load_clip(model_name: str = "ViT-B-32", pretrained: str | Path | None = None) -> nn.Module:
    """An open_clip model, random init or from a local checkpoint file (never downloads)."""
    import open_clip

    if pretrained is not None and not Path(pretrained).is_file():
        raise InputError(f"{pretrained}: CLIP checkpoint not found")
    try:
        model = open_clip.create_model(model_name, pretrained=str(pretrained) if pretrained else None)
    except RuntimeError as exc:
        raise InputError(f"{pretrained}: not a {model_name} checkpoint ({str(exc)[:200]})") from None
    return model.eval()


def add_visual_lora(model: nn.Module, r: int = 8, alpha: float = 32.0) -> list[nn.Parameter]:
    """LoRA on ``attn.out_proj`` and ``mlp.c_proj`` of the visual tower (thesis 3.2.6)."""
    return add_lora(model.visual, LORA_TARGETS, r, alpha)


class ClipEncoder:
    """Encoder protocol over a CLIP visual tower: BGR crops -> L2-normalised image embeddings."""

    def __init__(self, model: nn.Module) -> None:
        self.model = model.eval()
        size = model.visual.image_size
        self.input_size = int(size[0] if isinstance(size, tuple | list) else size)
        with torch.no_grad():
            self.dim = int(self._forward(torch.zeros(1, 3, self.input_size, self.input_size)).shape[1])

    def _forward(self, x: torch.Tensor) -> torch.Tensor:
        mean = torch.tensor(CLIP_MEAN).view(1, 3, 1, 1)
        std = torch.tensor(CLIP_STD).view(1, 3, 1, 1)
        return self.model.encode_image((x - mean) / std, normalize=True)

    def tensor(self, crops: list[np.ndarray]) -> torch.Tensor:
        from perception.classification.encoder import crops_to_tensor

        return torch.from_numpy(crops_to_tensor(crops, self.input_size))

    @torch.no_grad()
    def embed(self, crops: list[np.ndarray]) -> np.ndarray:
        if not crops:
            return np.zeros((0, self.dim), np.float32)
        return self._forward(self.tensor(crops)).numpy().astype(np.float32)


def clip_prototypes(
    encoder: ClipEncoder, crops: list[np.ndarray], labels: np.ndarray, num_classes: int
) -> np.ndarray:
    """Visual prototypes (thesis 3.4): mean normalised embedding of the training crops per class."""
    return build_prototypes(encoder.embed(crops), np.asarray(labels), num_classes)
