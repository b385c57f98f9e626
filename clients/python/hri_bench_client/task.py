"""The nodes' logic as plain code, without a bus (as the bench splits its own nodes): a unit test
drives it message by message."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Iterable, Optional, Sequence

from . import wire
from .rule import DecisionRule, FeatureWindow, TrackDetector, WindowModel


@dataclass
class Person:
    """One person a perception + intent detector reports for a frame."""

    #: Stable across frames while it is the same person.
    track_id: int
    #: ``[x_min, y_min, width, height]`` in pixels: the scorer attributes decisions by it.
    box: Sequence[float]
    #: The probability of intent for this frame, or ``None`` if the detector has none yet.
    probability: Optional[float]


class Tracks:
    """One decision rule state per track id; forgotten on a new case."""

    def __init__(self, rule: DecisionRule):
        self.rule = rule
        self.detectors: dict = {}

    def reset(self) -> None:
        self.detectors = {}

    def decide(self, track_id: int, probability: Optional[float], box: Iterable[float]) -> dict:
        """One frame of one track through the rule: its ``intent/state`` entry."""
        detector = self.detectors.get(track_id)
        if detector is None:
            detector = self.detectors[track_id] = TrackDetector(self.rule)
        decision = detector.update(probability)
        return {
            "track_id": int(track_id),
            "probability": decision.probability,
            "run": decision.run,
            "decided": decision.decided,
            "first_decision": decision.first_decision,
            "box": [float(v) for v in box],
        }

    def message(self, frame: int, tracks: list) -> dict:
        """An ``intent/state`` message."""
        return {
            "version": wire.WIRE_VERSION,
            "frame": int(frame),
            "tau": self.rule.tau,
            "k_run": self.rule.k_run,
            "tracks": tracks,
        }


class IntentTask:
    """``perception/people`` in, ``intent/state`` out: ``model`` maps a track's window of raw
    features ``(15, 58)`` to the newest frame's probability."""

    def __init__(self, model: WindowModel, rule: DecisionRule):
        self.model = model
        self.tracks = Tracks(rule)
        self.windows: dict = {}

    def reset(self) -> None:
        self.tracks.reset()
        self.windows = {}

    def step(self, people: dict) -> dict:
        if people.get("version") != wire.WIRE_VERSION:
            raise wire.WireError(
                f"perception/people of wire version {people.get('version')}, expected {wire.WIRE_VERSION}"
            )
        tracks = []
        for person in people["people"]:
            track_id = person["track_id"]
            window = self.windows.setdefault(track_id, FeatureWindow()).push(person["features"])
            tracks.append(self.tracks.decide(track_id, float(self.model(window)), person["box"]))
        return self.tracks.message(people["frame"], tracks)


class PerceptionIntentTask:
    """A camera frame in, ``perception/people`` and ``intent/state`` out: ``detector(frame)``
    returns the :class:`hri_bench_client.Person` list it sees in a :class:`wire.Frame`."""

    def __init__(self, detector: Callable[[wire.Frame], list], rule: DecisionRule):
        self.detector = detector
        self.tracks = Tracks(rule)

    def reset(self) -> None:
        self.tracks.reset()

    def step(self, frame: wire.Frame) -> tuple:
        people = self.detector(frame)
        perceived = {
            "version": wire.WIRE_VERSION,
            "frame": frame.frame,
            "time_ns": frame.time_ns,
            # Its own people are its business: the bench scores the intent state's boxes.
            "people": [],
            "timings": {
                "pose_ms": 0.0,
                "face_ms": 0.0,
                "emotion_ms": 0.0,
                "features_ms": 0.0,
                "tracking_ms": 0.0,
            },
        }
        tracks = [self.tracks.decide(p.track_id, p.probability, p.box) for p in people]
        return perceived, self.tracks.message(frame.frame, tracks)
