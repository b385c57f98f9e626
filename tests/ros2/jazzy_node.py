"""A stand-in for a ROS 2 Jazzy detector on rmw_zenoh_cpp, for tests/ros2.rs: written from
rmw_zenoh's documented formats and rosbags' message definitions, not from the bench's code.

It plays rmw_zenohd (a Zenoh router on --listen) and one node on it: it declares the liveliness
tokens a ROS 2 node declares, subscribes to the bench's topics, checks every sample's key
expression, type hash (computed by rosbags), attachment and CDR (decoded by rosbags), runs the
exported default model on the features and publishes its probabilities as
vision_msgs/msg/Detection2DArray on /hri_bench/intent/decisions. It ends when the bench's node
token goes away and writes what it saw to --summary; any check that failed is listed there and
makes it exit 1.
"""

import argparse
import json
import queue
import re
import struct
import sys
import time

import numpy as np
import zenoh
from rosbags.typesys import Stores, get_typestore, get_types_from_msg

from hri_bench_client import FeatureWindow, OnnxWindowModel

# vision_msgs 4.1.1 (ROS 2 Jazzy), which rosbags does not ship.
VISION_MSGS = {
    "vision_msgs/msg/Point2D": "float64 x\nfloat64 y\n",
    "vision_msgs/msg/Pose2D": "vision_msgs/Point2D position\nfloat64 theta\n",
    "vision_msgs/msg/BoundingBox2D": "vision_msgs/Pose2D center\nfloat64 size_x\nfloat64 size_y\n",
    "vision_msgs/msg/ObjectHypothesis": "string class_id\nfloat64 score\n",
    "vision_msgs/msg/ObjectHypothesisWithPose": "vision_msgs/ObjectHypothesis hypothesis\n"
    "geometry_msgs/PoseWithCovariance pose\n",
    "vision_msgs/msg/Detection2D": "std_msgs/Header header\nvision_msgs/ObjectHypothesisWithPose[] results\n"
    "vision_msgs/BoundingBox2D bbox\nstring id\n",
    "vision_msgs/msg/Detection2DArray": "std_msgs/Header header\nvision_msgs/Detection2D[] detections\n",
}

# What each of the bench's topics carries (docs/ros2.md).
TOPICS = {
    "/hri_bench/camera/image_raw": "sensor_msgs/msg/Image",
    "/hri_bench/camera/camera_info": "sensor_msgs/msg/CameraInfo",
    "/hri_bench/joint_states": "sensor_msgs/msg/JointState",
    "/hri_bench/perception/people": "vision_msgs/msg/Detection2DArray",
    "/hri_bench/perception/features": "std_msgs/msg/Float32MultiArray",
    "/hri_bench/reset": "std_msgs/msg/String",
}
DECISIONS = "/hri_bench/intent/decisions"
WINDOW = 15
# rmw_zenoh's default QoS (reliable, volatile, keep last 10), as its tokens write it.
QOS = "::,10:,:,:,,"


def dds_type(type_name: str) -> str:
    package, kind, name = type_name.split("/")
    return f"{package}::{kind}::dds_::{name}_"


def mangle(name: str) -> str:
    return name.replace("/", "%")


class Node:
    def __init__(self, args):
        self.args = args
        self.domain = args.domain
        self.store = get_typestore(Stores.ROS2_JAZZY)
        types = {}
        for name, text in VISION_MSGS.items():
            types.update(get_types_from_msg(text, name))
        self.store.register(types)
        self.hashes = {t: self.store.hash_rihs01(t) for t in set(TOPICS.values())}
        self.errors: list = []
        self.counts: dict = {topic: 0 for topic in TOPICS}
        self.sequences: dict = {}
        self.bench_tokens: set = set()
        self.bench_gone = False
        self.samples: "queue.Queue" = queue.Queue()
        self.windows: dict = {}
        self.seen: dict = {}
        self.people = None
        self.last_image_stamp = None
        self.decisions_sent = 0
        self.model = OnnxWindowModel(args.model)

        config = zenoh.Config()
        config.insert_json5("mode", '"router"')
        config.insert_json5("scouting/multicast/enabled", "false")
        config.insert_json5("scouting/gossip/enabled", "false")
        config.insert_json5("listen/endpoints", json.dumps([args.listen]))
        self.session = zenoh.open(config)
        self.zid = str(self.session.zid())
        node = f"@ros2_lv/{self.domain}/{self.zid}/0/0/NN/%/%/jazzy_detector"
        self.tokens = [self.session.liveliness().declare_token(node)]
        decisions_hash = self.store.hash_rihs01("vision_msgs/msg/Detection2DArray")
        entity = 10
        for topic, type_name in list(TOPICS.items()) + [(DECISIONS, "vision_msgs/msg/Detection2DArray")]:
            kind = "MP" if topic == DECISIONS else "MS"
            key = (f"@ros2_lv/{self.domain}/{self.zid}/0/{entity}/{kind}/%/%/jazzy_detector/{mangle(topic)}/"
                   f"{dds_type(type_name)}/{self.store.hash_rihs01(type_name)}/{QOS}")
            self.tokens.append(self.session.liveliness().declare_token(key))
            entity += 1
        self.decision_key = (f"{self.domain}/{DECISIONS.strip('/')}/{dds_type('vision_msgs/msg/Detection2DArray')}/"
                             f"{decisions_hash}")
        self.publisher = self.session.declare_publisher(self.decision_key)
        self.sequence = 0
        self.subscriber = self.session.declare_subscriber(f"{self.domain}/hri_bench/**", self.samples.put)
        self.graph = self.session.liveliness().declare_subscriber(
            f"@ros2_lv/{self.domain}/**", self.on_token, history=True
        )

    def error(self, text: str) -> None:
        if len(self.errors) < 20:
            self.errors.append(text)

    def on_token(self, sample) -> None:
        key = str(sample.key_expr)
        if f"/{self.zid}/" in key:
            return
        if sample.kind == zenoh.SampleKind.DELETE:
            if key.endswith("/NN/%/%/hri_bench"):
                self.bench_gone = True
            return
        self.bench_tokens.add(key)

    def check_key(self, key: str) -> str:
        """The topic of a data key `<domain>/<topic>/<type>/<hash>`, its type and hash checked."""
        match = re.fullmatch(r"(\d+)/(.+)/([a-z_]+)::msg::dds_::([A-Za-z0-9]+)_/(RIHS01_[0-9a-f]{64})", key)
        if match is None:
            self.error(f"key {key} is not <domain>/<topic>/<pkg>::msg::dds_::<Type>_/<RIHS01 hash>")
            return ""
        domain, topic, package, name, type_hash = match.groups()
        topic = "/" + topic
        type_name = f"{package}/msg/{name}"
        if int(domain) != self.domain:
            self.error(f"key {key}: domain {domain}, expected {self.domain}")
        if TOPICS.get(topic) != type_name:
            self.error(f"key {key}: {type_name} on {topic}, expected {TOPICS.get(topic)}")
            return ""
        if type_hash != self.hashes[type_name]:
            self.error(f"key {key}: hash {type_hash}, rosbags computes {self.hashes[type_name]}")
        return topic

    def check_attachment(self, key: str, attachment) -> None:
        data = attachment.to_bytes() if attachment is not None else b""
        # i64 sequence number, i64 timestamp, then the 16-byte GID with its length (0x10).
        if len(data) != 33 or data[16] != 16:
            self.error(f"{key}: attachment {data.hex()} is not sequence, timestamp, 16-byte gid")
            return
        sequence, stamp = struct.unpack_from("<qq", data)
        expected = self.sequences.get(key, 0) + 1
        if sequence != expected:
            self.error(f"{key}: sequence number {sequence}, expected {expected}")
        self.sequences[key] = sequence
        if abs(stamp - time.time_ns()) > 120 * 10**9:
            self.error(f"{key}: source timestamp {stamp} is not now")

    def handle(self, sample) -> None:
        key = str(sample.key_expr)
        if key == self.decision_key:
            return  # its own decisions, which Zenoh delivers to its own subscriber too
        topic = self.check_key(key)
        if not topic:
            return
        self.check_attachment(key, sample.attachment)
        payload = sample.payload.to_bytes()
        if payload[:4] != b"\x00\x01\x00\x00":
            self.error(f"{topic}: encapsulation {payload[:4].hex()}, expected 00010000 (CDR little-endian)")
            return
        message = self.store.deserialize_cdr(payload, TOPICS[topic])
        self.counts[topic] += 1
        if topic == "/hri_bench/camera/image_raw":
            if message.encoding != "rgb8" or message.step != 3 * message.width:
                self.error(f"image: encoding {message.encoding}, step {message.step}, width {message.width}")
            if len(message.data) != message.step * message.height:
                self.error(f"image: {len(message.data)} bytes for {message.width}x{message.height}")
            self.last_image_stamp = (message.header.stamp.sec, message.header.stamp.nanosec)
        elif topic == "/hri_bench/camera/camera_info":
            k = message.k
            if not (k[0] > 0 and k[4] > 0 and k[8] == 1.0 and message.p[10] == 1.0):
                self.error(f"camera info: k {list(k)}, p {list(message.p)}")
        elif topic == "/hri_bench/joint_states":
            if list(message.name) != [f"joint{i}" for i in range(1, 7)] or len(message.position) != 6:
                self.error(f"joint state: {list(message.name)} {list(message.position)}")
        elif topic == "/hri_bench/reset":
            self.windows = {}
            self.seen = {}
        elif topic == "/hri_bench/perception/people":
            self.people = message
        elif topic == "/hri_bench/perception/features":
            self.answer(message)

    def answer(self, features) -> None:
        """Probabilities of the frame the last people message was stamped with."""
        people, self.people = self.people, None
        if people is None:
            self.error("features before their frame's people")
            return
        rows = features.layout.dim[0].size if features.layout.dim else 0
        columns = features.layout.dim[1].size if len(features.layout.dim) > 1 else 0
        data = np.asarray(features.data, dtype=np.float32)
        if columns != 59 or len(data) != rows * columns or rows != len(people.detections):
            self.error(f"features: {rows}x{columns} for {len(people.detections)} people")
            return
        types = self.store.types
        detections = []
        for row, person in zip(data.reshape(rows, columns), people.detections):
            track_id = int(row[0])
            if str(track_id) != person.id:
                self.error(f"features row of track {track_id} against detection {person.id}")
            window = self.windows.setdefault(track_id, FeatureWindow()).push(row[1:])
            self.seen[track_id] = self.seen.get(track_id, 0) + 1
            results = []
            if self.seen[track_id] >= WINDOW:
                hypothesis = types["vision_msgs/msg/ObjectHypothesis"](class_id="intent", score=float(self.model(window)))
                pose = types["geometry_msgs/msg/PoseWithCovariance"](
                    pose=types["geometry_msgs/msg/Pose"](
                        position=types["geometry_msgs/msg/Point"](x=0.0, y=0.0, z=0.0),
                        orientation=types["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
                    ),
                    covariance=np.zeros(36, dtype=np.float64),
                )
                results.append(types["vision_msgs/msg/ObjectHypothesisWithPose"](hypothesis=hypothesis, pose=pose))
            detections.append(types["vision_msgs/msg/Detection2D"](
                header=person.header, results=results, bbox=person.bbox, id=person.id))
        message = types["vision_msgs/msg/Detection2DArray"](header=people.header, detections=detections)
        self.sequence += 1
        attachment = struct.pack("<qq", self.sequence, time.time_ns()) + bytes([16]) + bytes(range(16))
        self.publisher.put(bytes(self.store.serialize_cdr(message, "vision_msgs/msg/Detection2DArray")),
                           attachment=attachment)
        self.decisions_sent += 1

    def check_tokens(self) -> None:
        pattern = (r"@ros2_lv/(\d+)/[0-9a-f]+/0/(\d+)/(MP|MS)/%/%/hri_bench/(%[A-Za-z0-9_%]+)/"
                   r"([a-z_]+)::msg::dds_::([A-Za-z0-9]+)_/(RIHS01_[0-9a-f]{64})/" + re.escape(QOS))
        entities = {}
        for token in self.bench_tokens:
            if re.fullmatch(rf"@ros2_lv/{self.domain}/[0-9a-f]+/0/0/NN/%/%/hri_bench", token):
                entities["node"] = "NN"
                continue
            match = re.fullmatch(pattern, token)
            if match is None:
                self.error(f"token {token} is not rmw_zenoh's")
                continue
            _, _, kind, topic, package, name, type_hash = match.groups()
            type_name = f"{package}/msg/{name}"
            if type_hash != self.store.hash_rihs01(type_name):
                self.error(f"token {token}: hash is not {type_name}'s")
            entities[topic.replace("%", "/")] = (kind, type_name)
        expected = {topic: ("MP", type_name) for topic, type_name in TOPICS.items()}
        expected[DECISIONS] = ("MS", "vision_msgs/msg/Detection2DArray")
        expected["node"] = "NN"
        if entities != expected:
            self.error(f"the bench's tokens {sorted(entities.items())}, expected {sorted(expected.items())}")

    def run(self) -> int:
        deadline = time.monotonic() + self.args.timeout
        print("ready", flush=True)
        while time.monotonic() < deadline:
            try:
                sample = self.samples.get(timeout=0.2)
            except queue.Empty:
                if self.bench_gone:
                    break
                continue
            try:
                self.handle(sample)
            except Exception as error:  # a bad sample is a failed check, not a crash
                self.error(f"{sample.key_expr}: {type(error).__name__}: {error}")
        else:
            self.error(f"the bench did not leave within {self.args.timeout} s")
        summary = {
            "counts": self.counts,
            "decisions_sent": self.decisions_sent,
            "tokens": sorted(self.bench_tokens),
            "keys": sorted(self.sequences),
            "errors": self.errors,
        }
        if not self.bench_tokens:
            self.errors.append("no token of the bench was seen")
        else:
            self.check_tokens()
        summary["errors"] = self.errors
        with open(self.args.summary, "w") as out:
            json.dump(summary, out, indent=1)
        self.session.close()
        return 1 if self.errors else 0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--listen", required=True)
    parser.add_argument("--model", required=True)
    parser.add_argument("--summary", required=True)
    parser.add_argument("--domain", type=int, default=0)
    parser.add_argument("--timeout", type=float, default=600.0)
    return Node(parser.parse_args()).run()


if __name__ == "__main__":
    sys.exit(main())
