import numpy as np
import pytest
import torch
import torch.nn.functional as F
from torch import nn

from app.errors import InputError
from perception.classification.encoder import OnnxEncoder, crops_to_tensor
from training.classifier_model import export_onnx


class TinyEncoder(nn.Module):
    def __init__(self):
        super().__init__()
        self.conv = nn.Conv2d(3, 8, 3, stride=2)
        self.fc = nn.Linear(8, 6)

    def forward(self, x):
        y = F.relu(self.conv((x * 255 - 127) / 128)).mean(dim=(2, 3))
        return F.normalize(self.fc(y), dim=1)


class FlatInput(nn.Module):
    def forward(self, x):
        return x * 2


def test_onnx_roundtrip_matches_torch(tmp_path):
    torch.manual_seed(0)
    model = TinyEncoder().eval()
    path = export_onnx(model, tmp_path / "tiny.onnx", size=24)
    enc = OnnxEncoder(path)
    assert enc.input_size == 24 and enc.dim == 6
    rng = np.random.default_rng(0)
    crops = [rng.integers(0, 256, (24, 24, 3), dtype=np.uint8) for _ in range(5)]
    crops.append(rng.integers(0, 256, (40, 30, 3), dtype=np.uint8))  # resized to 24 on the way in
    got = enc.embed(crops)
    with torch.no_grad():
        want = model(torch.from_numpy(crops_to_tensor(crops, 24))).numpy()
    np.testing.assert_allclose(got, want, atol=1e-5)
    np.testing.assert_allclose(np.linalg.norm(got, axis=1), 1.0, atol=1e-5)
    assert enc.embed([]).shape == (0, 6)


def test_crops_to_tensor_is_rgb_unit_range():
    crop = np.zeros((4, 4, 3), np.uint8)
    crop[..., 0] = 255  # blue in BGR
    t = crops_to_tensor([crop], 4)
    assert t.shape == (1, 3, 4, 4) and t[0, 2].max() == 1.0 and t[0, 0].max() == 0.0


@pytest.mark.filterwarnings("ignore::DeprecationWarning")
def test_bad_model_files(tmp_path):
    with pytest.raises(InputError, match="nothere.onnx: classifier encoder model not found"):
        OnnxEncoder(tmp_path / "nothere.onnx")
    good = export_onnx(TinyEncoder().eval(), tmp_path / "good.onnx", size=24)
    trunc = tmp_path / "trunc.onnx"
    trunc.write_bytes(good.read_bytes()[: len(good.read_bytes()) // 2])
    with pytest.raises(InputError, match="trunc.onnx: not a loadable ONNX model"):
        OnnxEncoder(trunc)
    flat = tmp_path / "flat.onnx"
    torch.onnx.export(FlatInput(), (torch.rand(2, 5),), str(flat), input_names=["x"], dynamo=False)
    with pytest.raises(InputError, match=r"flat.onnx: encoder input must be N x 3 x S x S"):
        OnnxEncoder(flat)


def test_flip_tta_makes_the_embedding_mirror_invariant(tmp_path):
    torch.manual_seed(1)
    path = export_onnx(TinyEncoder().eval(), tmp_path / "tiny.onnx", size=24)
    plain, tta = OnnxEncoder(path), OnnxEncoder(path, flip_tta=True)
    rng = np.random.default_rng(1)
    crops = [rng.integers(0, 256, (24, 24, 3), dtype=np.uint8) for _ in range(4)]
    mirrored = [c[:, ::-1].copy() for c in crops]
    # The tiny encoder is not mirror-symmetric, so without TTA a mirrored crop embeds differently ...
    assert np.abs(plain.embed(crops) - plain.embed(mirrored)).max() > 1e-3
    # ... with TTA crop and mirror give the same unit vector: the mean of both plain embeddings.
    got = tta.embed(crops)
    np.testing.assert_allclose(got, tta.embed(mirrored), atol=1e-5)
    mean = plain.embed(crops) + plain.embed(mirrored)
    np.testing.assert_allclose(got, mean / np.linalg.norm(mean, axis=1, keepdims=True), atol=1e-5)
    assert tta.embed([]).shape == (0, 6)
