#!/usr/bin/env python3
"""Peer of `hri-bench bench perception`: the same three ONNX models through Python's
onnxruntime on the same frames, with the same preprocessing (MoveNet: long side scaled to 256, short side padded to a
multiple of 32,
BlazeFace on the head regions Rust used, 64x64 grey emotion crops of the faces Rust found).

Usage: perception_peer.py DIR THREADS ITERATIONS  (DIR holds frame-N.png + regions-N.json)
Prints JSON: {"frames": {name: median_ms}, "total_ms": median over frames}.
"""
import json
import os
import sys
import time

import numpy as np
import onnxruntime as ort
from PIL import Image

MODELS = os.path.join(os.environ.get("HRI_BENCH_CACHE", os.path.expanduser("~/.cache/hri-bench")), "models")


def session(name, threads):
    options = ort.SessionOptions()
    options.intra_op_num_threads = threads
    options.inter_op_num_threads = 1
    options.add_session_config_entry("session.intra_op.allow_spinning", "0")
    options.add_session_config_entry("session.inter_op.allow_spinning", "0")
    return ort.InferenceSession(os.path.join(MODELS, name), options, providers=["CPUExecutionProvider"])


def crop(image, x, y, side, size):
    return image.transform((size, size), Image.Transform.EXTENT, (x, y, x + side, y + side), Image.Resampling.BILINEAR)


def main():
    folder, threads, iterations = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
    pose, face, emotion = (session(n, threads) for n in ("movenet-multipose.onnx", "blazeface.onnx", "emotion.onnx"))
    names = sorted(f[:-4] for f in os.listdir(folder) if f.startswith("frame-") and f.endswith(".png"))
    medians = {}
    for name in names:
        image = Image.open(os.path.join(folder, name + ".png")).convert("RGB")
        regions = json.load(open(os.path.join(folder, name.replace("frame", "regions") + ".json")))
        times = []
        for _ in range(iterations):
            start = time.perf_counter()
            w, h = image.size
            scale = 256 / max(w, h)
            in_w, in_h = (-(-round(v * scale) // 32) * 32 for v in (w, h))
            x0, y0 = -(in_w - w * scale) / 2 / scale, -(in_h - h * scale) / 2 / scale
            boxed = image.transform((in_w, in_h), Image.Transform.EXTENT, (x0, y0, x0 + in_w / scale, y0 + in_h / scale), Image.Resampling.BILINEAR)
            pose.run(None, {pose.get_inputs()[0].name: np.asarray(boxed, dtype=np.int32)[None]})
            for x, y, s in regions["heads"]:
                patch = np.asarray(crop(image, x, y, s, 256), dtype=np.float32) / 127.5 - 1.0
                face.run(None, {face.get_inputs()[0].name: patch[None]})
            if regions["faces"]:
                batch = []
                for x, y, s in regions["faces"]:
                    g = np.asarray(crop(image, x, y, s, 64), dtype=np.float32) @ np.array([0.2989, 0.587, 0.114], dtype=np.float32) / 255.0
                    batch.append(((g - 0.5) * 2.0)[:, :, None])
                emotion.run(None, {emotion.get_inputs()[0].name: np.stack(batch).astype(np.float32)})
            times.append((time.perf_counter() - start) * 1e3)
        medians[name] = float(np.median(times))
    print(json.dumps({"frames": medians, "threads": threads}))


if __name__ == "__main__":
    main()
