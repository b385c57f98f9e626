"""The bench's wire format (``hri-bench topics`` prints it; ``src/wire/topics.rs`` defines it).

Keys are ``hri/<run>/<topic>``. ``camera/image`` is a 32-byte little-endian header followed by
``width * height * 3`` bytes of RGB8; every other topic is UTF-8 JSON with a ``version`` field.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np

#: Wire version of every message; the runner refuses a node that speaks another.
WIRE_VERSION = 2

CAMERA_IMAGE = "camera/image"
CAMERA_INFO = "camera/info"
ARM_STATE = "arm/state"
PERCEPTION_PEOPLE = "perception/people"
INTENT_STATE = "intent/state"
RUN_CONTROL = "run/control"
NODE_STATUS = "node/status"
NODE_READY = "node/ready"

#: Frames a window holds, and the paper's feature width (34 coordinates, 17 confidences, 7
#: emotions).
WINDOW = 15
FEATURE_DIM = 58

_HEADER = struct.Struct("<4sHHQQII")
HEADER_LEN = _HEADER.size  # 32


def key(run_id: str, topic: str) -> str:
    """The key of ``topic`` in run ``run_id``."""
    return f"hri/{run_id}/{topic}"


class WireError(ValueError):
    """A message that is not what the wire format says, with the reason."""


@dataclass
class Frame:
    """One camera frame with what the runner sent with it."""

    frame: int
    time_ns: int
    #: ``(height, width, 3)`` uint8, rows top to bottom.
    image: np.ndarray
    #: ``camera/info`` of this frame (intrinsics fx, fy, cx, cy and the optical frame's pose).
    camera: dict | None = None
    #: ``arm/state`` of this frame (joint positions, link poses).
    arm: dict | None = None


def decode_frame(data: bytes) -> Frame:
    """Decodes a ``camera/image`` message, checking magic, version, encoding and length."""
    if len(data) < HEADER_LEN:
        raise WireError(f"camera/image: {len(data)} bytes, shorter than the {HEADER_LEN}-byte header")
    magic, version, encoding, frame, time_ns, width, height = _HEADER.unpack_from(data)
    if magic != b"HRIF":
        raise WireError(f"camera/image: bad magic {magic!r}, expected HRIF")
    if version != WIRE_VERSION:
        raise WireError(f"camera/image: wire version {version}, expected {WIRE_VERSION}")
    if encoding != 1:
        raise WireError(f"camera/image: encoding {encoding}, expected 1 (rgb8)")
    body = memoryview(data)[HEADER_LEN:]
    if len(body) != width * height * 3:
        raise WireError(
            f"camera/image: {len(body)} bytes of pixels for {width}×{height} rgb8, expected {width * height * 3}"
        )
    image = np.frombuffer(body, dtype=np.uint8).reshape(height, width, 3)
    return Frame(frame=frame, time_ns=time_ns, image=image)


def encode_frame(frame: int, time_ns: int, image: np.ndarray) -> bytes:
    """Encodes a ``camera/image`` message (for tests and tools)."""
    height, width, _ = image.shape
    header = _HEADER.pack(b"HRIF", WIRE_VERSION, 1, frame, time_ns, width, height)
    return header + np.ascontiguousarray(image, dtype=np.uint8).tobytes()
