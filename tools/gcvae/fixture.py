"""Builds the ONNX fixture that checks c3d-model's runtime against Python's
onnxruntime: one Chebyshev (K = 1) graph convolution with a skip term and a
segment max-pool, from exactly the operators the GCVAE's export is limited
to (issue 13): Gather, Mul and ReduceSum over a padded neighbour table, then
Gather and ReduceMax over padded segment members. No sparse tensors, no
ScatterElements.

    python3 tools/gcvae/fixture.py tests/data/model

writes graph_conv.onnx and graph_conv.json (the input and the outputs of
onnxruntime, which the script first checks against numpy). The weights come
from a fixed seed, so the files rebuild byte for byte.
"""
import json
import pathlib
import sys

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

N, K, F, H = 12, 4, 3, 5  # nodes, neighbour slots, input and output features
# A ring of 12 nodes cut into three segments of four; segment 2 is padded
# by repeating a member, as the pooling table of an uneven hierarchy is.
SEGMENTS = [[0, 1, 2, 3], [4, 5, 6, 7], [8, 9, 10, 10]]


def tables():
    nbr = np.zeros((N, K), np.int64)
    wts = np.zeros((N, K, 1), np.float32)
    for i in range(N):
        ring = [(i - 1) % N, (i + 1) % N]
        if i % 3 == 0:
            ring.append((i + 6) % N)  # a chord, so degrees differ
        for k in range(K):
            if k < len(ring):
                nbr[i, k], wts[i, k, 0] = ring[k], 1.0 / len(ring)
            else:
                nbr[i, k] = i  # padding: itself, weight 0
    return nbr, wts


def build():
    rng = np.random.default_rng(13)
    nbr, wts = tables()
    w0 = rng.normal(size=(F, H)).astype(np.float32)
    w1 = rng.normal(size=(F, H)).astype(np.float32)
    bias = rng.normal(size=(H,)).astype(np.float32)
    pool = np.array(SEGMENTS, np.int64)
    init = [
        numpy_helper.from_array(a, n)
        for a, n in [(nbr, "nbr"), (wts, "wts"), (w0, "w0"), (w1, "w1"), (bias, "bias"),
                     (pool, "pool"), (np.array([1], np.int64), "axis1")]
    ]
    nodes = [
        helper.make_node("Gather", ["x", "nbr"], ["gathered"], axis=0),  # N K F
        helper.make_node("Mul", ["gathered", "wts"], ["weighted"]),
        helper.make_node("ReduceSum", ["weighted", "axis1"], ["mean"], keepdims=0),  # N F
        helper.make_node("MatMul", ["x", "w0"], ["self_term"]),
        helper.make_node("MatMul", ["mean", "w1"], ["nbr_term"]),
        helper.make_node("Add", ["self_term", "nbr_term"], ["sum"]),
        helper.make_node("Add", ["sum", "bias"], ["pre"]),
        helper.make_node("Relu", ["pre"], ["features"]),  # N H
        helper.make_node("Gather", ["features", "pool"], ["members"], axis=0),  # P M H
        helper.make_node("ReduceMax", ["members"], ["pooled"], axes=[1], keepdims=0),  # P H
    ]
    graph = helper.make_graph(
        nodes, "c3d_graph_conv_fixture",
        [helper.make_tensor_value_info("x", TensorProto.FLOAT, [N, F])],
        [helper.make_tensor_value_info("features", TensorProto.FLOAT, [N, H]),
         helper.make_tensor_value_info("pooled", TensorProto.FLOAT, [len(SEGMENTS), H])],
        init,
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)],
                              producer_name="c3d tools/gcvae/fixture.py")
    model.ir_version = 8
    onnx.checker.check_model(model, full_check=True)
    return model, (nbr, wts, w0, w1, bias, pool)


def numpy_reference(x, params):
    nbr, wts, w0, w1, bias, pool = params
    mean = (x[nbr] * wts).sum(axis=1)
    features = np.maximum(x @ w0 + mean @ w1 + bias, 0)
    return features, features[pool].max(axis=1)


def main(out):
    import onnxruntime as ort

    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    model, params = build()
    path = out / "graph_conv.onnx"
    path.write_bytes(model.SerializeToString())
    x = np.random.default_rng(7).normal(size=(N, F)).astype(np.float32)
    session = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    features, pooled = session.run(["features", "pooled"], {"x": x})
    want_f, want_p = numpy_reference(x, params)
    assert np.abs(features - want_f).max() < 1e-5 and np.abs(pooled - want_p).max() < 1e-5
    reference = {
        "onnxruntime": ort.__version__,
        "x": {"shape": list(x.shape), "data": x.ravel().tolist()},
        "features": {"shape": list(features.shape), "data": features.ravel().tolist()},
        "pooled": {"shape": list(pooled.shape), "data": pooled.ravel().tolist()},
    }
    (out / "graph_conv.json").write_text(json.dumps(reference, indent=1) + "\n")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "tests/data/model")
