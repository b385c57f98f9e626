#!/usr/bin/env python3
"""Whether two safetensors files hold the same tensors, byte for byte, whatever the header order.

Usage: python3 scripts/compare_safetensors.py A.safetensors B.safetensors

Two trainings of the same model can write their header's keys in different orders, so `cmp`
can differ while every tensor is equal. Prints one line per tensor that differs (or is missing
on one side) and a summary; exits 0 when all are equal, 1 otherwise or on a bad file. Standard
library only.
"""

import json
import struct
import sys


def fail(message):
    print(f"compare_safetensors: error: {message}", file=sys.stderr)
    sys.exit(1)


def tensors(path):
    """Name -> (dtype, shape, bytes) of every tensor in a safetensors file."""
    try:
        with open(path, "rb") as handle:
            data = handle.read()
    except OSError as error:
        fail(f"{path}: cannot read: {error}")
    if len(data) < 8:
        fail(f"{path}: {len(data)} bytes, shorter than the 8-byte header length")
    (header_len,) = struct.unpack("<Q", data[:8])
    if 8 + header_len > len(data):
        fail(f"{path}: header length {header_len} runs past the file's {len(data)} bytes")
    try:
        header = json.loads(data[8:8 + header_len])
    except ValueError as error:
        fail(f"{path}: the header is not JSON: {error}")
    body = data[8 + header_len:]
    out = {}
    for name, entry in header.items():
        if name == "__metadata__":
            continue
        try:
            start, end = entry["data_offsets"]
            out[name] = (entry["dtype"], tuple(entry["shape"]), body[start:end])
        except (KeyError, TypeError, ValueError):
            fail(f"{path}: tensor {name!r} lacks dtype, shape or data_offsets")
    return out


def main(argv):
    if len(argv) != 2:
        fail("expected A.safetensors B.safetensors")
    a, b = tensors(argv[0]), tensors(argv[1])
    differing = 0
    for name in sorted(set(a) | set(b)):
        if name not in a or name not in b:
            print(f"{name}: only in {argv[0] if name in a else argv[1]}")
            differing += 1
        elif a[name] != b[name]:
            print(f"{name}: differs ({a[name][0]} {a[name][1]} against {b[name][0]} {b[name][1]})")
            differing += 1
    total = len(set(a) | set(b))
    print(f"{total - differing} of {total} tensors equal")
    sys.exit(0 if differing == 0 else 1)


if __name__ == "__main__":
    main(sys.argv[1:])
