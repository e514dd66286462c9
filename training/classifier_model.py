"""Crop embedding encoder: EfficientNet-Lite0 + LoRA on the later 1x1 convs + linear embedding head.

The early blocks stay frozen at their ImageNet weights, so their output can be cached once per crop
(``frozen_features``) and training runs only the later blocks (``tail_embedding``). LoRA (peft)
targets the pointwise expand/project convs of the later blocks, the CNN analogue of the thesis's
``attn.out_proj`` / ``mlp.c_proj`` in CLIP. For export the LoRA weights are merged into the convs.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import torch
import torch.nn.functional as F
from torch import nn

from training.models.efficientnet_lite import HEAD_CHANNELS, EfficientNetLite0, build_lite0, normalize_input

# Blocks [0, FROZEN_BLOCKS) are frozen and cached; LoRA goes on the 1x1 convs of the rest.
FROZEN_BLOCKS = 8


def lora_target_regex(first_block: int = FROZEN_BLOCKS, n_blocks: int = 16) -> str:
    """peft ``target_modules`` regex for the expand/project convs of blocks ``first_block``..end."""
    ids = "|".join(str(i) for i in range(first_block, n_blocks))
    return rf"backbone\._blocks\.({ids})\.(_expand_conv|_project_conv)"


class CropEncoder(nn.Module):
    """RGB [0, 1] crops (N x 3 x S x S) -> L2-normalised embeddings (N x dim)."""

    def __init__(
        self, backbone: EfficientNetLite0, dim: int = 128, frozen_blocks: int = FROZEN_BLOCKS
    ) -> None:
        super().__init__()
        self.backbone = backbone
        self.head = nn.Linear(HEAD_CHANNELS, dim)
        self.frozen_blocks = frozen_blocks
        self.dim = dim

    def frozen_features(self, x: torch.Tensor) -> torch.Tensor:
        """Output of the frozen blocks for RGB [0, 1] input (cacheable)."""
        b = self.backbone
        y = b.act(b._bn0(b._conv_stem(normalize_input(x))))
        for block in b._blocks[: self.frozen_blocks]:
            y = block(y)
        return y

    def tail_embedding(self, feat: torch.Tensor) -> torch.Tensor:
        """Embedding from cached frozen-block features."""
        b = self.backbone
        y = feat
        for block in b._blocks[self.frozen_blocks :]:
            y = block(y)
        y = b.act(b._bn1(b._conv_head(y))).mean(dim=(2, 3))
        return F.normalize(self.head(y), dim=1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.tail_embedding(self.frozen_features(x))


def build_encoder(
    dim: int = 128, lora_r: int = 8, lora_alpha: int = 32, lora_dropout: float = 0.0, pretrained: bool = True
) -> nn.Module:
    """Pretrained Lite0 encoder with LoRA adapters; only LoRA weights and the head are trainable."""
    from peft import LoraConfig, get_peft_model

    enc = CropEncoder(build_lite0(pretrained=pretrained), dim)
    cfg = LoraConfig(
        r=lora_r,
        lora_alpha=lora_alpha,
        lora_dropout=lora_dropout,
        target_modules=lora_target_regex(enc.frozen_blocks),
        modules_to_save=["head"],
    )
    model = get_peft_model(enc, cfg)
    return model


def base_encoder(model: nn.Module) -> CropEncoder:
    """The underlying :class:`CropEncoder` of a peft-wrapped (or plain) encoder."""
    return model.get_base_model() if hasattr(model, "get_base_model") else model


def merged_encoder(model: nn.Module) -> CropEncoder:
    """A plain :class:`CropEncoder` with LoRA merged in (a copy; ``model`` is unchanged)."""
    import copy

    m = copy.deepcopy(model)
    if hasattr(m, "merge_and_unload"):
        m = m.merge_and_unload()
    return m.eval()


def export_onnx(encoder: nn.Module, path: str | Path, size: int) -> Path:
    """Export an encoder taking N x 3 x size x size RGB [0, 1] to ONNX (dynamic batch)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    encoder = encoder.eval()
    dummy = torch.rand(2, 3, size, size)
    with warnings.catch_warnings():
        # The TorchScript exporter is deprecated but needs no onnxscript and gives a plain graph.
        warnings.simplefilter("ignore", DeprecationWarning)
        _export(encoder, dummy, path)
    return path


def _export(encoder: nn.Module, dummy: torch.Tensor, path: Path) -> None:
    torch.onnx.export(
        encoder,
        (dummy,),
        str(path),
        input_names=["crops"],
        output_names=["embedding"],
        dynamic_axes={"crops": {0: "n"}, "embedding": {0: "n"}},
        opset_version=17,
        dynamo=False,
    )
