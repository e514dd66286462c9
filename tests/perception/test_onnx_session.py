"""The one onnxruntime session builder: settings reach the session, bad files name themselves."""

from __future__ import annotations

import pytest
import torch

from app.errors import InputError
from perception.onnx_session import open_session


class _Double(torch.nn.Module):
    def forward(self, x):
        return 2 * x


@pytest.mark.filterwarnings("ignore::DeprecationWarning")
def test_the_session_gets_the_asked_threads_and_spin_setting_and_runs(tmp_path):
    path = tmp_path / "double.onnx"
    torch.onnx.export(_Double(), (torch.rand(1, 3),), str(path), input_names=["x"], dynamo=False)
    for spin in (True, False):
        s = open_session(path, "test model", ["NoSuchProvider", "CPUExecutionProvider"], 2, spin)
        opts = s.get_session_options()
        assert opts.intra_op_num_threads == 2 and s.get_providers() == ["CPUExecutionProvider"]
        assert opts.get_session_config_entry("session.intra_op.allow_spinning") == ("1" if spin else "0")
        (y,) = s.run(None, {"x": torch.ones(1, 3).numpy()})
        assert y.tolist() == [[2.0, 2.0, 2.0]]


def test_missing_truncated_and_garbage_files_are_named(tmp_path):
    with pytest.raises(InputError, match=r"gone\.onnx: classifier encoder model not found"):
        open_session(tmp_path / "gone.onnx", "classifier encoder model")
    tiny = tmp_path / "tiny.onnx"
    tiny.write_bytes(b"\x08\x01")
    with pytest.raises(InputError, match=r"tiny\.onnx: detector model is truncated \(2 bytes\)"):
        open_session(tiny, "detector model")
    junk = tmp_path / "junk.onnx"
    junk.write_bytes(b"not a protobuf at all " * 10)
    with pytest.raises(InputError, match=r"junk\.onnx: not a loadable ONNX model"):
        open_session(junk, "detector model")
