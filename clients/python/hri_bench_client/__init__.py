"""Join an hri-bench run from Python: your detector as the intent node or as the perception +
intent node, with the bench's protocol and decision rule done for you."""

from .node import IntentNode, PerceptionIntentNode, Person, session_config
from .onnx_model import OnnxWindowModel
from .rule import Decision, DecisionRule, FeatureWindow, TrackDetector
from .task import IntentTask, PerceptionIntentTask, Tracks
from .wire import WIRE_VERSION, Frame, WireError, decode_frame, encode_frame, key

__all__ = [
    "Decision",
    "DecisionRule",
    "FeatureWindow",
    "Frame",
    "IntentNode",
    "IntentTask",
    "OnnxWindowModel",
    "PerceptionIntentNode",
    "PerceptionIntentTask",
    "Person",
    "TrackDetector",
    "Tracks",
    "WIRE_VERSION",
    "WireError",
    "decode_frame",
    "encode_frame",
    "key",
    "session_config",
]
