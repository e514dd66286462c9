"""Crop encoders: image crops -> L2-normalised embeddings.

The shipped encoders are ONNX graphs with one float input ``crops`` (N x 3 x S x S, RGB in [0, 1])
and one output ``embedding`` (N x D) that is already L2-normalised; input normalisation is inside
the graph so that the runtime only converts BGR uint8 to RGB float.
"""

from __future__ import annotations

from pathlib import Path
from typing import Protocol

import cv2
import numpy as np

from common.errors import InputError
from perception.onnx_session import open_session


class Encoder(Protocol):
    """Anything that maps BGR uint8 crops to (N, D) L2-normalised float32 embeddings."""

    input_size: int
    dim: int

    def embed(self, crops: list[np.ndarray]) -> np.ndarray: ...


def crops_to_tensor(crops: list[np.ndarray], size: int) -> np.ndarray:
    """BGR uint8 crops (any size; resized if needed) -> N x 3 x size x size float32 RGB in [0, 1]."""
    out = np.empty((len(crops), 3, size, size), np.float32)
    for i, c in enumerate(crops):
        if c.ndim == 2:
            c = cv2.cvtColor(c, cv2.COLOR_GRAY2BGR)
        if c.shape[:2] != (size, size):
            c = cv2.resize(c, (size, size), interpolation=cv2.INTER_AREA)
        out[i] = c[:, :, ::-1].transpose(2, 0, 1) / 255.0
    return out


def l2_normalize(x: np.ndarray, eps: float = 1e-12) -> np.ndarray:
    """Row-wise L2 normalisation."""
    x = np.asarray(x, np.float32)
    return x / np.maximum(np.linalg.norm(x, axis=-1, keepdims=True), eps)


class OnnxEncoder:
    """ONNX Runtime crop encoder (CPU by default)."""

    def __init__(
        self, path: str | Path, providers: list[str] | None = None, threads: int = 1, flip_tta: bool = False
    ) -> None:
        """Load ``path``.

        Args:
            path: ONNX encoder, N x 3 x S x S in, N x D out.
            providers: onnxruntime execution providers (CPU when None).
            threads: intra-op threads.
            flip_tta: embed each crop and its mirror image in one batch and average the two
                embeddings (mirror-invariant; the encoders are trained on mirrored crops too).
        """
        self.path = Path(path)
        self.flip_tta = flip_tta
        self.session = open_session(self.path, "classifier encoder model", providers, threads)
        inputs, outputs = self.session.get_inputs(), self.session.get_outputs()
        if len(inputs) != 1 or len(outputs) < 1:
            raise InputError(f"{self.path}: encoder must have one input and one output")
        shape = inputs[0].shape
        if len(shape) != 4 or shape[1] != 3 or not isinstance(shape[2], int) or shape[2] != shape[3]:
            raise InputError(f"{self.path}: encoder input must be N x 3 x S x S, got {shape}")
        out_shape = outputs[0].shape
        if len(out_shape) != 2 or not isinstance(out_shape[1], int):
            raise InputError(f"{self.path}: encoder output must be N x D, got {out_shape}")
        self.input_name = inputs[0].name
        self.input_size = int(shape[2])
        self.dim = int(out_shape[1])

    def embed(self, crops: list[np.ndarray]) -> np.ndarray:
        """Embed BGR crops; returns (N, D) float32 L2-normalised rows."""
        if not crops:
            return np.zeros((0, self.dim), np.float32)
        x = crops_to_tensor(crops, self.input_size)
        n = len(x)
        if self.flip_tta:
            x = np.concatenate([x, x[..., ::-1]])
        (emb,) = self.session.run(None, {self.input_name: x})[:1]
        emb = l2_normalize(emb)
        if self.flip_tta:
            emb = l2_normalize(emb[:n] + emb[n:])
        return emb
