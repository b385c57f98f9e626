#!/usr/bin/env python3
"""Peer renderer for `hri-bench bench render --peer`: draws the scene hri-bench exported
(same meshes, same camera, same size) with pyrender (OpenGL through EGL, Mesa llvmpipe on a
CPU-only machine) and prints the median milliseconds per frame for colour + depth readback.

Usage: PYOPENGL_PLATFORM=egl python peer_render.py SCENE_DIR FRAMES
Scene folder: scene.json plus mesh_K.bin files written by hri-bench (little-endian
u32 vertex count, u32 index count, then f32 positions (n×3), f32 normals (n×3),
f32 colours (n×3), u32 indices)."""
import json
import os
import sys
import time

import numpy as np

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
import pyrender  # noqa: E402


def load_mesh(path):
    with open(path, "rb") as f:
        n, m = np.frombuffer(f.read(8), dtype="<u4")
        data = np.frombuffer(f.read(), dtype=np.uint8)
    floats = data[: n * 9 * 4].view("<f4").reshape(3, n, 3)
    indices = data[n * 9 * 4 :].view("<u4")[:m].reshape(-1, 3)
    return floats[0], floats[1], floats[2], indices


def main():
    scene_dir, frames = sys.argv[1], int(sys.argv[2])
    desc = json.load(open(os.path.join(scene_dir, "scene.json")))
    scene = pyrender.Scene(ambient_light=desc["ambient"], bg_color=desc["background"] + [1.0])
    for name in desc["meshes"]:
        positions, normals, colors, indices = load_mesh(os.path.join(scene_dir, name))
        primitive = pyrender.Primitive(
            positions=positions, normals=normals, color_0=np.c_[colors, np.ones(len(colors))],
            indices=indices, mode=pyrender.constants.GLTF.TRIANGLES,
        )
        scene.add(pyrender.Mesh([primitive]))
    k = desc["intrinsics"]
    camera = pyrender.IntrinsicsCamera(k["fx"], k["fy"], k["cx"], k["cy"], znear=0.05, zfar=50.0)
    # hri-bench's optical frame (z forward, y down) → OpenGL's (−z forward, y up).
    pose = np.array(desc["world_from_camera"]) @ np.diag([1.0, -1.0, -1.0, 1.0])
    scene.add(camera, pose=pose)
    light = pyrender.DirectionalLight(color=np.ones(3), intensity=2.5)
    direction = -np.array(desc["light_direction"]) / np.linalg.norm(desc["light_direction"])
    z = direction
    x = np.cross([0.0, 0.0, 1.0], z)
    x = x / np.linalg.norm(x) if np.linalg.norm(x) > 1e-9 else np.array([1.0, 0.0, 0.0])
    y = np.cross(z, x)
    light_pose = np.eye(4)
    light_pose[:3, :3] = np.c_[x, y, z]
    scene.add(light, pose=light_pose)
    renderer = pyrender.OffscreenRenderer(k["width"], k["height"])
    renderer.render(scene)  # warm-up: shader compile, buffer upload
    times = []
    for _ in range(frames):
        start = time.perf_counter()
        renderer.render(scene)
        times.append((time.perf_counter() - start) * 1000.0)
    renderer.delete()
    times.sort()
    print(json.dumps({"median_ms": times[len(times) // 2], "frames": frames}))


if __name__ == "__main__":
    main()
