"""The int8 quantiser's options reach the model: 7-bit weights, nodes kept in fp32, its metadata."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import onnx
import onnxruntime as ort
import pytest
from onnx import TensorProto, helper, numpy_helper

from training.onnx_quantize import QuantOptions, nodes_kept_fp32, quantize_static_qdq


def _tiny_convnet(path: Path, depthwise_head: bool = False) -> Path:
    """image -> /stem/Conv (3->8, 3x3) -> Relu -> /head/Conv (8->8, or depthwise) -> Relu ->
    /out_heat/Conv (8->1)."""
    rng = np.random.default_rng(0)

    def conv(name: str, cin: int, cout: int, k: int, x: str, y: str) -> tuple:
        group = cout if depthwise_head and name == "/head/Conv" else 1
        shape = (cout, cin // group, k, k)
        w = numpy_helper.from_array((rng.normal(0, 0.3, shape)).astype(np.float32), name + "_w")
        b = numpy_helper.from_array(rng.normal(0, 0.1, cout).astype(np.float32), name + "_b")
        node = helper.make_node(
            "Conv", [x, name + "_w", name + "_b"], [y], name=name, pads=[k // 2] * 4, group=group
        )
        return node, [w, b]

    nodes, inits = [], []
    for spec in (
        ("/stem/Conv", 3, 8, 3, "scaled", "s"),
        ("/head/Conv", 8, 8, 3, "s_relu", "h"),
        ("/out_heat/Conv", 8, 1, 1, "h_relu", "heat"),
    ):
        n, i = conv(*spec)
        nodes.append(n)
        inits += i
    nodes.insert(0, helper.make_node("Div", ["image", "c255"], ["scaled"], name="/norm/Div"))
    nodes.insert(2, helper.make_node("Relu", ["s"], ["s_relu"], name="/stem/Relu"))
    nodes.insert(4, helper.make_node("Relu", ["h"], ["h_relu"], name="/head/Relu"))
    inits.append(numpy_helper.from_array(np.array(255.0, np.float32), "c255"))
    graph = helper.make_graph(
        nodes,
        "tiny",
        [helper.make_tensor_value_info("image", TensorProto.FLOAT, [1, 3, 32, 32])],
        [helper.make_tensor_value_info("heat", TensorProto.FLOAT, [1, 1, 32, 32])],
        inits,
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    model.ir_version = 8
    onnx.save(model, str(path))
    return path


def _frames(n: int = 8) -> list[np.ndarray]:
    rng = np.random.default_rng(1)
    return [rng.integers(0, 256, (32, 32, 3), dtype=np.uint8) for _ in range(n)]


def _weights_of(model: onnx.ModelProto) -> dict[str, np.ndarray]:
    """Quantised weight tensors (int8) by initializer name."""
    return {
        i.name: numpy_helper.to_array(i)
        for i in model.graph.initializer
        if i.data_type == TensorProto.INT8 and len(i.dims) == 4
    }


@pytest.fixture
def fp32_model(tmp_path: Path) -> Path:
    return _tiny_convnet(tmp_path / "tiny.onnx")


def test_reduce_range_keeps_weights_to_7_bits_and_records_the_options(fp32_model, tmp_path):
    full = quantize_static_qdq(fp32_model, tmp_path / "full_int8.onnx", _frames())
    rr = quantize_static_qdq(
        fp32_model, tmp_path / "rr_int8.onnx", _frames(), QuantOptions(reduce_range=True)
    )
    full_w, rr_w = _weights_of(onnx.load(str(full))), _weights_of(onnx.load(str(rr)))
    assert len(full_w) == len(rr_w) == 3
    # Full range: per-channel symmetric weights reach +-127; 7-bit ones stay within +-64, so two
    # products of a uint8 activation fit the 16-bit sums of a CPU without dot-product instructions.
    assert max(int(np.abs(w).max()) for w in full_w.values()) == 127
    assert max(int(np.abs(w).max()) for w in rr_w.values()) <= 64
    meta = {p.key: p.value for p in onnx.load(str(rr)).metadata_props}
    assert meta["quant_reduce_range"] == "True" and meta["quant_calibrate_method"] == "minmax"
    # Both still compute what the fp32 model does, to quantisation error.
    x = _frames(1)[0].transpose(2, 0, 1)[None].astype(np.float32)
    ref = ort.InferenceSession(str(fp32_model), providers=["CPUExecutionProvider"]).run(None, {"image": x})[0]
    for q in (full, rr):
        got = ort.InferenceSession(str(q), providers=["CPUExecutionProvider"]).run(None, {"image": x})[0]
        assert np.corrcoef(got.ravel(), ref.ravel())[0, 1] > 0.99


def test_nodes_named_by_group_stay_fp32(fp32_model, tmp_path):
    assert nodes_kept_fp32(fp32_model, ("stem", "outputs")) == ["/stem/Conv", "/stem/Relu", "/out_heat/Conv"]
    with pytest.raises(ValueError, match="no node"):
        nodes_kept_fp32(fp32_model, ("/nothing/",))
    q = onnx.load(
        str(
            quantize_static_qdq(
                fp32_model,
                tmp_path / "keep_int8.onnx",
                _frames(),
                QuantOptions(reduce_range=True, keep_fp32=("stem", "outputs")),
            )
        )
    )
    fp32_weights = {i.name for i in q.graph.initializer if i.data_type == TensorProto.FLOAT}
    convs = {n.name: n for n in q.graph.node if n.op_type == "Conv"}
    # The kept convolutions read their float weights directly; the head's reads a dequantised int8 one.
    assert convs["/stem/Conv"].input[1] in fp32_weights
    assert convs["/out_heat/Conv"].input[1] in fp32_weights
    assert convs["/head/Conv"].input[1] not in fp32_weights
    assert len(_weights_of(q)) == 1


def test_bad_option_names_are_refused_by_name(fp32_model, tmp_path):
    with pytest.raises(ValueError, match="calibration method 'median'"):
        quantize_static_qdq(
            fp32_model, tmp_path / "x.onnx", _frames(), QuantOptions(calibrate_method="median")
        )
    assert not (tmp_path / "x.onnx").exists()


def test_full_range_depthwise_keeps_8_bit_weights_where_the_kernel_sums_in_32_bits(tmp_path):
    fp32 = _tiny_convnet(tmp_path / "dw.onnx", depthwise_head=True)
    opt = QuantOptions(reduce_range=True, full_range_depthwise=True)
    q = onnx.load(str(quantize_static_qdq(fp32, tmp_path / "dw_int8.onnx", _frames(), opt)))
    inits = {i.name: numpy_helper.to_array(i) for i in q.graph.initializer}
    producer = {o: n for n in q.graph.node for o in n.output}
    convs = {n.name: n for n in q.graph.node if n.op_type == "Conv"}

    def weight_and_bias(conv: str) -> tuple:
        w_dq, b_dq = (producer[x] for x in convs[conv].input[1:3])
        return inits[w_dq.input[0]], inits[w_dq.input[1]], inits[b_dq.input[0]], inits[b_dq.input[1]]

    w, w_scale, b, b_scale = weight_and_bias("/head/Conv")
    assert int(np.abs(w).max()) == 127  # the depthwise convolution keeps its 8 bits
    for conv in ("/stem/Conv", "/out_heat/Conv"):
        assert int(np.abs(weight_and_bias(conv)[0]).max()) <= 64  # the GEMM ones get 7
    # the bias moved with its weight: its scale is the input's scale times the new weight scale
    x_dq = producer[convs["/head/Conv"].input[0]]
    np.testing.assert_allclose(b_scale, inits[x_dq.input[1]] * w_scale, rtol=1e-5)
    np.testing.assert_allclose(
        b * b_scale,
        numpy_helper.to_array(
            next(i for i in onnx.load(str(fp32)).graph.initializer if i.name == "/head/Conv_b")
        ),
        atol=float(b_scale.max()),
    )
