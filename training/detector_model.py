"""Small-target detector: EfficientNet-Lite0 (to stride 16) -> FPN -> CenterNet-style head at stride 4.

Outputs per stride-4 cell: an "airborne object" centre heatmap (class-agnostic), the distances from the
cell centre to the four box sides (l, t, r, b in input pixels; decoded boxes are tight because they are
trained with a GIoU loss against the labelled box) and class logits (an optional extra cue).

The exported graph takes a BGR float image in [0, 255] (N x 3 x H x W, H and W multiples of 16) so the
runtime only resizes and transposes.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F  # noqa: N812
from torch import nn

from training.models.efficientnet_lite import FEATURE_CHANNELS, build_lite0

OUT_STRIDE = 4


def _conv_bn_relu(cin: int, cout: int, k: int = 3) -> nn.Sequential:
    conv = nn.Conv2d(cin, cout, k, padding=k // 2, bias=False)
    return nn.Sequential(conv, nn.BatchNorm2d(cout), nn.ReLU(True))


class CenterDetector(nn.Module):
    """Lite0 features at strides 4/8/16, top-down FPN, one shared 3x3 head conv, three 1x1 outputs."""

    def __init__(self, pretrained: bool = True, fpn_ch: int = 64, num_classes: int = 4) -> None:
        super().__init__()
        bb = build_lite0(pretrained=pretrained)
        # BGR input: permute the stem's input channels once instead of flipping every frame.
        with torch.no_grad():
            bb._conv_stem.weight.copy_(bb._conv_stem.weight.flip(1))
        self.stem = nn.Sequential(bb._conv_stem, bb._bn0, nn.ReLU6(inplace=True))
        ends = dict(bb.stage_ends)
        last16 = max(i for i, s in ends.items() if s == 16)
        self.blocks = nn.ModuleList(bb._blocks[: last16 + 1])
        # Output taps: the last block of each stride (4, 8, 16).
        self.taps = {max(i for i, s in ends.items() if s == st and i <= last16): st for st in (4, 8, 16)}
        self.lat4 = nn.Conv2d(FEATURE_CHANNELS[4], fpn_ch, 1)
        self.lat8 = nn.Conv2d(FEATURE_CHANNELS[8], fpn_ch, 1)
        self.lat16 = nn.Conv2d(FEATURE_CHANNELS[16], fpn_ch, 1)
        self.smooth8 = _conv_bn_relu(fpn_ch, fpn_ch)
        self.smooth4 = _conv_bn_relu(fpn_ch, fpn_ch)
        self.head = _conv_bn_relu(fpn_ch, fpn_ch)
        self.out_heat = nn.Conv2d(fpn_ch, 1, 1)
        self.out_box = nn.Conv2d(fpn_ch, 4, 1)
        self.out_cls = nn.Conv2d(fpn_ch, num_classes, 1)
        nn.init.constant_(self.out_heat.bias, -4.6)  # prior 0.01: few cells hold a target
        nn.init.normal_(self.out_box.weight, std=0.01)
        nn.init.constant_(self.out_box.bias, 0.5)

    def backbone_parameters(self) -> list[nn.Parameter]:
        return list(self.stem.parameters()) + list(self.blocks.parameters())

    def head_parameters(self) -> list[nn.Parameter]:
        ids = {id(p) for p in self.backbone_parameters()}
        return [p for p in self.parameters() if id(p) not in ids]

    def raw(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Logits: heat (N,1,h,w), box log-distances (N,4,h,w), class logits (N,C,h,w)."""
        y = self.stem((x - 127.0) / 128.0)
        feats = {}
        for i, block in enumerate(self.blocks):
            y = block(y)
            if i in self.taps:
                feats[self.taps[i]] = y
        p16 = self.lat16(feats[16])
        p8 = self.smooth8(self.lat8(feats[8]) + F.interpolate(p16, scale_factor=2.0, mode="nearest"))
        p4 = self.smooth4(self.lat4(feats[4]) + F.interpolate(p8, scale_factor=2.0, mode="nearest"))
        h = self.head(p4)
        return self.out_heat(h), self.out_box(h), self.out_cls(h)

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Exported outputs: heat in [0,1], ltrb distances in input pixels, class probabilities."""
        heat, box, cls = self.raw(x)
        ltrb = torch.exp(box.clamp(-6.0, 6.0)) * OUT_STRIDE
        return torch.sigmoid(heat), ltrb, torch.softmax(cls, dim=1)


def cell_centres(h: int, w: int, device: torch.device | None = None) -> tuple[torch.Tensor, torch.Tensor]:
    """Pixel coordinates (x, y) of the stride-4 cell centres, each (h, w)."""
    ys = (torch.arange(h, device=device, dtype=torch.float32) + 0.5) * OUT_STRIDE
    xs = (torch.arange(w, device=device, dtype=torch.float32) + 0.5) * OUT_STRIDE
    return xs[None, :].expand(h, w), ys[:, None].expand(h, w)
