#!/usr/bin/env python3
"""Quantise MoveNet MultiPose and BlazeFace to int8 with ONNX Runtime's own tools.

Called by `hri-bench` (`hri_bench::running::quantized`) inside the runtime venv that `scripts/setup`
installs (onnxruntime 1.32 and onnx 1.23), on calibration frames the sim rendered and the head
regions the fp32 pipeline searched for faces in. Writes, into OUT_DIR:

- `<name>.int8-static.onnx`: static QDQ of every convolution but the heads (the last Conv on
  each path to an output stays fp32: quantising the heatmap and score logits zeroed MoveNet's
  keypoint confidences), activations uint8 and weights int8 per channel with reduce_range
  (7-bit weights: without VNNI, as on the reference machine, uint8 x int8 products saturate
  int16 in MLAS's kernels), calibrated min-max on exactly the inputs the Rust pipeline feeds:
  MoveNet on each frame letterboxed to a long side of 256, BlazeFace on each head region
  scaled to 256 x 256;
- `<name>.int8-dynamic.onnx`: dynamic quantisation of Conv and MatMul (weights int8,
  activations at run time);
- `manifest.json`: the tool versions, the calibration inputs and the sha256 of each source.

The emotion net stays fp32: it is 0.13 GFLOP of a 1.8 GFLOP frame.

Usage: quantize_models.py FRAMES_DIR MODELS_DIR OUT_DIR
  FRAMES_DIR holds calib-*.png and, for each, calib-*.regions.json ({"heads": [[x, y, side]]}).
"""

import glob
import json
import os
import sys

import numpy as np
import onnx
import onnxruntime
from onnxruntime.quantization import (CalibrationDataReader, CalibrationMethod, QuantFormat,
                                      QuantType, quantize_dynamic, quantize_static)
from onnxruntime.quantization.shape_inference import quant_pre_process
from PIL import Image

from convert_models import sha256  # the same digest the models' manifest uses

POSE_LONG_SIDE = 256
FACE_INPUT = 256


def pose_input(image):
    """MoveNet's input as `hri_perception::pose` builds it: long side scaled to 256, each side
    padded up to a multiple of 32 around the centred image, int32 RGB."""
    w, h = image.size
    scale = POSE_LONG_SIDE / max(w, h)
    in_w, in_h = (-(-round(v * scale) // 32) * 32 for v in (w, h))
    x0, y0 = -(in_w - w * scale) / 2 / scale, -(in_h - h * scale) / 2 / scale
    boxed = image.transform((in_w, in_h), Image.Transform.EXTENT,
                            (x0, y0, x0 + in_w / scale, y0 + in_h / scale), Image.Resampling.BILINEAR)
    return np.asarray(boxed, dtype=np.int32)[None]


def face_inputs(image, heads):
    """BlazeFace's inputs: each head region scaled to 256 x 256, RGB in [-1, 1]."""
    out = []
    for x, y, side in heads:
        patch = image.transform((FACE_INPUT, FACE_INPUT), Image.Transform.EXTENT,
                                (x, y, x + side, y + side), Image.Resampling.BILINEAR)
        out.append((np.asarray(patch, dtype=np.float32) / 127.5 - 1.0)[None])
    return out


class Feeds(CalibrationDataReader):
    def __init__(self, name, arrays):
        self.name = name
        self.arrays = iter(arrays)

    def get_next(self):
        value = next(self.arrays, None)
        return None if value is None else {self.name: value}


def head_convs(model_path):
    """Conv nodes from which no other Conv is reachable: the output heads."""
    model = onnx.load(model_path)
    consumers = {}
    for node in model.graph.node:
        for name in node.input:
            consumers.setdefault(name, []).append(node)
    heads = []
    for node in model.graph.node:
        if node.op_type != "Conv":
            continue
        seen, stack, feeds_conv = set(), list(node.output), False
        while stack and not feeds_conv:
            for consumer in consumers.get(stack.pop(), []):
                if consumer.name in seen:
                    continue
                seen.add(consumer.name)
                if consumer.op_type == "Conv":
                    feeds_conv = True
                    break
                stack.extend(consumer.output)
        if not feeds_conv:
            heads.append(node.name)
    return heads


def input_name(path):
    session = onnxruntime.InferenceSession(path, providers=["CPUExecutionProvider"])
    return session.get_inputs()[0].name


def main():
    if len(sys.argv) != 4:
        raise SystemExit(__doc__)
    frames_dir, models_dir, out_dir = sys.argv[1:]
    frames = sorted(glob.glob(os.path.join(frames_dir, "calib-*.png")))
    if not frames:
        raise SystemExit(f"quantize_models: no calib-*.png in {frames_dir}")
    pose_feeds, face_feeds = [], []
    for path in frames:
        image = Image.open(path).convert("RGB")
        with open(path[:-4] + ".regions.json") as handle:
            heads = json.load(handle)["heads"]
        pose_feeds.append(pose_input(image))
        face_feeds.extend(face_inputs(image, heads))
    if not face_feeds:
        raise SystemExit(f"quantize_models: the frames in {frames_dir} hold no head region")
    os.makedirs(out_dir, exist_ok=True)
    manifest = {
        "onnxruntime": onnxruntime.__version__,
        "onnx": onnx.__version__,
        "calibration": {"frames": len(frames), "pose_inputs": len(pose_feeds),
                        "face_inputs": len(face_feeds), "method": "min-max"},
        "static": "QDQ of Conv but the output heads, activations uint8, weights int8 per channel, reduce_range",
        "dynamic": "Conv and MatMul: weights int8, activations quantised at run time",
        "models": {},
    }
    for name, feeds in (("movenet-multipose", pose_feeds), ("blazeface", face_feeds)):
        source = os.path.join(models_dir, name + ".onnx")
        prepared = os.path.join(out_dir, name + ".prepared.onnx")
        quant_pre_process(source, prepared, skip_symbolic_shape=True)
        heads = head_convs(prepared)
        static = os.path.join(out_dir, name + ".int8-static.onnx")
        quantize_static(prepared, static, Feeds(input_name(source), feeds),
                        quant_format=QuantFormat.QDQ, activation_type=QuantType.QUInt8,
                        weight_type=QuantType.QInt8, per_channel=True, reduce_range=True,
                        op_types_to_quantize=["Conv"], nodes_to_exclude=heads,
                        calibrate_method=CalibrationMethod.MinMax)
        dynamic = os.path.join(out_dir, name + ".int8-dynamic.onnx")
        quantize_dynamic(prepared, dynamic, weight_type=QuantType.QInt8,
                         op_types_to_quantize=["Conv", "MatMul"])
        os.remove(prepared)
        manifest["models"][name] = {"source_sha256": sha256(source), "fp32_heads": heads,
                                    "static_bytes": os.path.getsize(static),
                                    "dynamic_bytes": os.path.getsize(dynamic)}
    with open(os.path.join(out_dir, "manifest.json"), "w") as handle:
        json.dump(manifest, handle, indent=2)


if __name__ == "__main__":
    main()
