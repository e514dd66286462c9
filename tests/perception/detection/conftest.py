"""Tiny synthetic ONNX graphs standing in for the real detector and an RF-DETR export."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import onnx
import pytest
from onnx import TensorProto, helper, numpy_helper


def make_centernet_graph(path: Path, ltrb_px: float = 4.0) -> Path:
    """heat = 4x4 average pool of the channel-mean image / 255; ltrb = constant; cls uniform."""
    nodes = [
        helper.make_node("ReduceMean", ["image"], ["grey"], axes=[1], keepdims=1),
        helper.make_node("AveragePool", ["grey"], ["pooled"], kernel_shape=[4, 4], strides=[4, 4]),
        helper.make_node("Div", ["pooled", "c255"], ["heat"]),
        helper.make_node("Mul", ["heat", "zero"], ["z"]),
        helper.make_node("Add", ["z", "cpx"], ["one_box"]),
        helper.make_node("Concat", ["one_box"] * 4, ["ltrb"], axis=1),
        helper.make_node("Add", ["z", "quarter"], ["one_cls"]),
        helper.make_node("Concat", ["one_cls"] * 4, ["cls"], axis=1),
    ]
    inits = [
        numpy_helper.from_array(np.array(v, np.float32), n)
        for n, v in (("c255", 255.0), ("zero", 0.0), ("cpx", ltrb_px), ("quarter", 0.25))
    ]
    graph = helper.make_graph(
        nodes,
        "tiny_centernet",
        [helper.make_tensor_value_info("image", TensorProto.FLOAT, [1, 3, "h", "w"])],
        [
            helper.make_tensor_value_info("heat", TensorProto.FLOAT, [1, 1, "h4", "w4"]),
            helper.make_tensor_value_info("ltrb", TensorProto.FLOAT, [1, 4, "h4", "w4"]),
            helper.make_tensor_value_info("cls", TensorProto.FLOAT, [1, 4, "h4", "w4"]),
        ],
        inits,
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 13)])
    model.ir_version = 8
    onnx.save(model, str(path))
    return path


def make_rfdetr_graph(path: Path, dets: np.ndarray, labels: np.ndarray, size: int = 64) -> Path:
    """RF-DETR-shaped export: input 1x3xSxS, outputs dets 1xQx4 (cxcywh, 0..1) and labels 1xQx(C+1) logits.

    Outputs are the constants plus 0 * mean(input), so the graph really consumes its input.
    """
    nodes = [
        helper.make_node("ReduceMean", ["input"], ["m"], keepdims=0),
        helper.make_node("Mul", ["m", "zero"], ["z"]),
        helper.make_node("Add", ["dets_c", "z"], ["dets"]),
        helper.make_node("Add", ["labels_c", "z"], ["labels"]),
    ]
    inits = [
        numpy_helper.from_array(np.array(0.0, np.float32), "zero"),
        numpy_helper.from_array(dets.astype(np.float32), "dets_c"),
        numpy_helper.from_array(labels.astype(np.float32), "labels_c"),
    ]
    graph = helper.make_graph(
        nodes,
        "tiny_rfdetr",
        [helper.make_tensor_value_info("input", TensorProto.FLOAT, [1, 3, size, size])],
        [
            helper.make_tensor_value_info("dets", TensorProto.FLOAT, list(dets.shape)),
            helper.make_tensor_value_info("labels", TensorProto.FLOAT, list(labels.shape)),
        ],
        inits,
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 13)])
    model.ir_version = 8
    onnx.save(model, str(path))
    return path


@pytest.fixture
def centernet_onnx(tmp_path: Path) -> Path:
    return make_centernet_graph(tmp_path / "tiny_det.onnx")


@pytest.fixture
def rfdetr_graph():
    """Factory: ``rfdetr_graph(path, dets, labels, size=64) -> path``."""
    return make_rfdetr_graph
