"""The paper's sequence decision, applied per track as frames arrive, exactly as the bench's
intent node applies it (``intent/src/detector.rs``, ``intent/src/warm_up.rs``)."""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from typing import Callable, Optional

import numpy as np

from .wire import FEATURE_DIM, WINDOW

#: A window model: ``(WINDOW, FEATURE_DIM)`` float32 raw features, oldest first → the newest
#: frame's probability of intent.
WindowModel = Callable[[np.ndarray], float]


@dataclass
class Decision:
    """What the rule says after one frame of a track."""

    #: ``None`` during the warm-up (the track's first ``window - 1`` frames).
    probability: Optional[float]
    #: Consecutive frames ≥ τ ending with this one.
    run: int
    #: The rule holds now (run ≥ k_run).
    decided: bool
    #: The first frame of the track at which the rule holds.
    first_decision: bool


@dataclass
class DecisionRule:
    """τ, k_run and the window (the paper's defaults: 0.5, 7, 15)."""

    tau: float = 0.5
    k_run: int = 7
    window: int = WINDOW

    def __post_init__(self) -> None:
        if not 0.0 <= self.tau <= 1.0:
            raise ValueError(f"tau {self.tau}: expected a probability in [0, 1]")
        if not 1 <= self.k_run <= self.window:
            raise ValueError(f"k_run {self.k_run}: expected 1..={self.window} (the window)")


@dataclass
class TrackDetector:
    """One track's rule state."""

    rule: DecisionRule
    frames: int = 0
    run: int = 0
    ever_decided: bool = False

    def update(self, probability: Optional[float]) -> Decision:
        """Feeds the track's next frame; ``None`` (no probability) ends any run."""
        self.frames += 1
        if self.frames < max(self.rule.window, 1):
            probability = None
        if probability is None:
            self.run = 0
            return Decision(None, 0, False, False)
        self.run = self.run + 1 if probability >= self.rule.tau else 0
        decided = self.run >= self.rule.k_run
        first = decided and not self.ever_decided
        self.ever_decided |= decided
        return Decision(probability, self.run, decided, first)


@dataclass
class FeatureWindow:
    """A track's last ``WINDOW`` raw feature vectors; until it has that many, its first frame is
    repeated in front (the bench's ONNX contract)."""

    frames: deque = field(default_factory=lambda: deque(maxlen=WINDOW))

    def push(self, features) -> np.ndarray:
        """Adds a frame; returns the ``(WINDOW, FEATURE_DIM)`` float32 window ending at it."""
        vector = np.asarray(features, dtype=np.float32)
        if vector.shape != (FEATURE_DIM,):
            raise ValueError(f"features of shape {vector.shape}, expected ({FEATURE_DIM},)")
        self.frames.append(vector)
        window = np.empty((WINDOW, FEATURE_DIM), dtype=np.float32)
        offset = WINDOW - len(self.frames)
        window[:offset] = self.frames[0]
        for i, frame in enumerate(self.frames):
            window[offset + i] = frame
        return window
