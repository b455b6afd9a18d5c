"""The ONNX fixture that tests/model.rs runs through Rust's ort: it passes
onnx.checker, onnxruntime agrees with numpy's graph convolution and pooling
on it, and tools/gcvae/fixture.py rebuilds the committed files byte for byte
(so the reference outputs are onnxruntime's, not edited by hand)."""
import pathlib
import sys

import numpy as np
import onnx

ROOT = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tools" / "gcvae"))
import fixture  # noqa: E402


def test_fixture_rebuilds_byte_for_byte(tmp_path):
    fixture.main(tmp_path)  # asserts onnxruntime == numpy within 1e-5
    for name in ["graph_conv.onnx", "graph_conv.json"]:
        assert (tmp_path / name).read_bytes() == (ROOT / "tests/data/model" / name).read_bytes(), name


def test_fixture_uses_only_the_export_operators():
    model = onnx.load(ROOT / "tests/data/model/graph_conv.onnx")
    onnx.checker.check_model(model, full_check=True)
    ops = {n.op_type for n in model.graph.node}
    assert ops <= {"Gather", "Mul", "ReduceSum", "MatMul", "Add", "Relu", "ReduceMax"}
    assert model.opset_import[0].version >= 17
    for init in model.graph.initializer:
        assert init.data_type in (onnx.TensorProto.FLOAT, onnx.TensorProto.INT64)


def test_numpy_reference_is_a_real_graph_convolution():
    _, params = fixture.build()
    nbr, wts, *_ = params
    # Each node averages its neighbours: weights sum to 1, padding has weight 0.
    assert np.allclose(wts.sum(axis=1), 1.0)
    x = np.arange(fixture.N, dtype=np.float32)[:, None].repeat(fixture.F, axis=1)
    mean = (x[nbr] * wts).sum(axis=1)
    assert np.isclose(mean[1, 0], (0 + 2) / 2) and np.isclose(mean[0, 0], (11 + 1 + 6) / 3)
