#!/usr/bin/env python3
"""FLOPs of the perception networks at the input shapes `hri-perception` feeds them, counted
from the ONNX graphs (`hri-bench bench perception` divides them by the measured stage times).

Counts the multiply-adds of Conv, ConvTranspose, MatMul and Gemm (2 FLOPs each), with every
shape taken from one ONNX Runtime run on zeros; element-wise ops are left out (they are a
few per cent of these networks and bound by memory, not arithmetic).

Usage: count_flops.py MODELS_DIR   (prints JSON: {model: {"input": shape, "gflop": G}})
"""

import json
import os
import sys

import numpy as np
import onnx
import onnxruntime

# The shapes the Rust pipeline feeds (640 x 480 frames): MoveNet at a long side of 256 with
# the short side padded to a multiple of 32, Lightning per followed person's crop, BlazeFace
# per head region, emotion per face.
INPUTS = {
    "movenet-multipose.onnx": [1, 192, 256, 3],
    "movenet-lightning.onnx": [1, 192, 192, 3],
    "blazeface.onnx": [1, 256, 256, 3],
    "blazeface-front.onnx": [1, 128, 128, 3],
    "emotion.onnx": [1, 64, 64, 1],
}


def count(path, shape):
    """Runs the model once on zeros of `shape` with every Conv/MatMul/Gemm output and operand
    exposed as a graph output, so that ONNX Runtime itself gives every shape."""
    model = onnx.load(path)
    initializers = {t.name: list(t.dims) for t in model.graph.initializer}
    wanted = []
    for node in model.graph.node:
        if node.op_type in ("Conv", "ConvTranspose", "MatMul", "Gemm"):
            wanted.extend(n for n in list(node.output[:1]) + list(node.input[:2])
                          if n not in initializers)
    present = {o.name for o in model.graph.output}
    for name in dict.fromkeys(wanted):
        if name not in present:
            model.graph.output.append(onnx.helper.ValueInfoProto(name=name))
    session = onnxruntime.InferenceSession(model.SerializeToString(),
                                           providers=["CPUExecutionProvider"])
    feed = session.get_inputs()[0]
    dtype = np.int32 if "int32" in feed.type else np.float32
    names = [o.name for o in session.get_outputs()]
    values = session.run(names, {feed.name: np.zeros(shape, dtype=dtype)})
    shapes = dict(initializers)
    shapes.update({n: list(v.shape) for n, v in zip(names, values)})
    flops = 0
    for node in model.graph.node:
        if node.op_type in ("Conv", "ConvTranspose"):
            out, weight = shapes[node.output[0]], shapes[node.input[1]]
            # weight [M, C/group, kh, kw]: each output element takes C/group * kh * kw MACs.
            flops += 2 * int(np.prod(out)) * int(np.prod(weight[1:]))
        elif node.op_type in ("MatMul", "Gemm"):
            out, a = shapes[node.output[0]], shapes[node.input[0]]
            transposed = any(at.name == "transA" and at.i for at in node.attribute)
            inner = a[-2] if node.op_type == "Gemm" and transposed else a[-1]
            flops += 2 * int(np.prod(out)) * int(inner)
    return flops


def main():
    if len(sys.argv) != 2:
        raise SystemExit(__doc__)
    result = {}
    for name, shape in INPUTS.items():
        result[name[:-5]] = {"input": shape,
                             "gflop": count(os.path.join(sys.argv[1], name), shape) / 1e9}
    print(json.dumps(result))


if __name__ == "__main__":
    main()
