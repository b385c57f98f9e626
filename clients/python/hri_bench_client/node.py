"""A node's side of the bench's protocol, at two entry points.

* :class:`IntentNode` reads ``perception/people`` (tracked people with the 58 raw features; never
  the truth) and publishes ``intent/state``.
* :class:`PerceptionIntentNode` reads the raw ``camera/image`` frames with ``camera/info`` and
  ``arm/state`` and publishes ``intent/state`` with the boxes the scorer attributes decisions
  by, and an empty ``perception/people`` (the runner's lockstep waits for one a frame).

Both answer every ``run/control`` start with ``node/ready`` (resetting their tracks once per
case), end on ``stop``, and report a message they cannot handle on ``node/status``, which
fails that case and not the run — as the bench's own nodes do (``src/running/nodes/mod.rs``).
"""

from __future__ import annotations

import json
import queue
import traceback
from typing import Callable, Optional, Sequence

import zenoh

from . import wire
from .rule import DecisionRule, WindowModel
from .task import IntentTask, PerceptionIntentTask, Person  # noqa: F401 - re-exported


#: What every session of the bench has unless the user's file sets it: no scouting, no listener.
_SAFE_DEFAULTS = {
    "mode": '"peer"',
    "scouting/multicast/enabled": "false",
    "scouting/gossip/enabled": "false",
    "listen/endpoints": "[]",
}


def session_config(
    connect: Sequence[str] = (), listen: Sequence[str] = (), config_file: Optional[str] = None
) -> "zenoh.Config":
    """The bench's session configuration: peer mode, multicast and gossip scouting off, only the
    endpoints given (no listener by default). A Zenoh configuration file (TLS, a router, client
    mode; docs/deploy.md) is read first, and each of those defaults applies where it sets nothing.
    """
    config = zenoh.Config.from_file(str(config_file)) if config_file else zenoh.Config()
    untouched = zenoh.Config()
    for key, value in _SAFE_DEFAULTS.items():
        # A value still equal to Zenoh's own default was not set by the file.
        if config.get_json(key) == untouched.get_json(key):
            config.insert_json5(key, value)
    if listen:
        config.insert_json5("listen/endpoints", json.dumps(list(listen)))
    if connect or not config_file:
        config.insert_json5("connect/endpoints", json.dumps(list(connect)))
    return config


class _Node:
    """The protocol around a task: the handshake, control and status."""

    name = "node"
    reads: tuple = ()
    #: The names it answers ``node/ready`` for.
    roles: tuple = ()

    def __init__(
        self, task, connect: str | Sequence[str] | None, run_id: str, config_file: Optional[str] = None
    ):
        self.task = task
        self.run_id = run_id
        if connect is None:
            endpoints = []
        else:
            endpoints = [connect] if isinstance(connect, str) else list(connect)
        self.session = zenoh.open(session_config(connect=endpoints, config_file=config_file))
        self._queue: "queue.Queue" = queue.Queue()
        self._case: Optional[str] = None
        self._subscribers = [
            self.session.declare_subscriber(
                wire.key(run_id, topic), lambda sample, t=topic: self._queue.put((t, sample))
            )
            for topic in (wire.RUN_CONTROL, *self.reads)
        ]

    def _put(self, topic: str, message: dict) -> None:
        # Each answer counts (the runner waits for it in lockstep): a full queue waits, never
        # drops it, as the bench's own nodes do.
        self.session.put(
            wire.key(self.run_id, topic),
            json.dumps(message).encode(),
            congestion_control=zenoh.CongestionControl.BLOCK,
        )

    def reset(self) -> None:
        """A new case: the task forgets its tracks."""
        self.task.reset()

    def handle(self, topic: str, payload: bytes) -> None:  # pragma: no cover - overridden
        raise NotImplementedError

    def serve(self, idle: Optional[Callable[[], bool]] = None) -> None:
        """Serves the run until ``stop`` (or until ``idle()`` returns True while no message
        waits); closes the session."""
        try:
            while True:
                try:
                    topic, sample = self._queue.get(timeout=0.05)
                except queue.Empty:
                    if idle is not None and idle():
                        return
                    continue
                payload = sample.payload.to_bytes()
                if topic == wire.RUN_CONTROL:
                    control = json.loads(payload)
                    if control.get("kind") == "stop":
                        return
                    if control.get("kind") == "start":
                        case = control["case"]
                        if case != self._case:
                            self.reset()
                            self._case = case
                        for role in self.roles:
                            self._put(
                                wire.NODE_READY,
                                {"version": wire.WIRE_VERSION, "node": role, "case": case},
                            )
                    continue
                try:
                    self.handle(topic, payload)
                except Exception as error:  # noqa: BLE001 - reported; the node goes on
                    traceback.print_exc()
                    self._put(
                        wire.NODE_STATUS,
                        {"node": self.name, "error": f"{type(error).__name__}: {error}"},
                    )
        finally:
            for subscriber in self._subscribers:
                subscriber.undeclare()
            self.session.close()


class IntentNode(_Node):
    """An intent node: ``model`` maps a track's window of raw features ``(15, 58)`` to the newest
    frame's probability (:class:`hri_bench_client.OnnxWindowModel`, or any callable)."""

    name = "intent"
    reads = (wire.PERCEPTION_PEOPLE,)
    roles = ("intent",)

    def __init__(
        self,
        model: WindowModel,
        connect,
        run_id: str,
        tau: float = 0.5,
        k_run: int = 7,
        config_file: Optional[str] = None,
    ):
        task = IntentTask(model, DecisionRule(tau=tau, k_run=k_run))
        super().__init__(task, connect, run_id, config_file)

    def handle(self, topic: str, payload: bytes) -> None:
        self._put(wire.INTENT_STATE, self.task.step(json.loads(payload)))


class PerceptionIntentNode(_Node):
    """A perception + intent node: ``detector(frame)`` gets each :class:`hri_bench_client.Frame`
    (image, camera info, arm state) and returns the :class:`Person` list it sees. Start the run
    with ``--external perception,intent``."""

    name = "perception"
    reads = (wire.CAMERA_INFO, wire.ARM_STATE, wire.CAMERA_IMAGE)
    roles = ("perception", "intent")

    def __init__(
        self,
        detector: Callable[[wire.Frame], list],
        connect,
        run_id: str,
        tau: float = 0.5,
        k_run: int = 7,
        config_file: Optional[str] = None,
    ):
        task = PerceptionIntentTask(detector, DecisionRule(tau=tau, k_run=k_run))
        super().__init__(task, connect, run_id, config_file)
        self._camera: dict = {}
        self._arm: dict = {}
        self._images: dict = {}

    def reset(self) -> None:
        super().reset()
        self._camera, self._arm, self._images = {}, {}, {}

    def handle(self, topic: str, payload: bytes) -> None:
        if topic == wire.CAMERA_INFO:
            info = json.loads(payload)
            self._camera[info["frame"]] = info
        elif topic == wire.ARM_STATE:
            state = json.loads(payload)
            self._arm[state["frame"]] = state
        else:
            frame = wire.decode_frame(payload)
            self._images[frame.frame] = frame
        self._flush()

    def _flush(self) -> None:
        """Answers each frame, in order, once its camera info and arm state are in (each topic
        arrives on its own subscriber, so their order is not the runner's), or once a later
        image shows they will not come."""
        while self._images:
            number = min(self._images)
            complete = number in self._camera and number in self._arm
            if not complete and max(self._images) == number:
                return
            frame = self._images.pop(number)
            frame.camera = self._camera.get(number)
            frame.arm = self._arm.get(number)
            for kept in (self._camera, self._arm):
                for old in [n for n in kept if n <= number]:
                    del kept[old]
            perceived, intent = self.task.step(frame)
            self._put(wire.PERCEPTION_PEOPLE, perceived)
            self._put(wire.INTENT_STATE, intent)
