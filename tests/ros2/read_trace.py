"""Reads a trace's ROS 2 channels as ROS tools do, for tests/ros2.rs: the official `mcap` reader
for the records, rosbags for the `ros2msg` schemas and the CDR. Each schema's type hash, computed
by rosbags from the schema's own text, must equal the one rosbags computes from its own copy of
the ROS definitions (vision_msgs, which rosbags lacks, against the hash rmw_zenoh keys carry).
Prints {topic: messages} as JSON; exits 1 naming what failed."""

import json
import sys

from mcap.reader import make_reader
from rosbags.typesys import Stores, get_typestore, get_types_from_msg

DETECTION_2D_ARRAY = "RIHS01_214274120007f4a683866481336b70310268cfa107aebe9d594a6acf75bda968"


def main(path: str) -> int:
    reference = get_typestore(Stores.ROS2_JAZZY)
    counts: dict = {}
    stores: dict = {}
    errors = []
    with open(path, "rb") as stream:
        for schema, channel, message in make_reader(stream).iter_messages():
            if channel.message_encoding != "cdr":
                continue
            if schema.encoding != "ros2msg":
                errors.append(f"{channel.topic}: schema encoding {schema.encoding}")
                continue
            if schema.name not in stores:
                store = get_typestore(Stores.EMPTY)
                store.register(get_types_from_msg(schema.data.decode(), schema.name))
                own = store.hash_rihs01(schema.name)
                expected = (reference.hash_rihs01(schema.name) if schema.name in reference.types
                            else DETECTION_2D_ARRAY)
                if own != expected:
                    errors.append(f"{schema.name}: the schema's text hashes to {own}, ROS's to {expected}")
                stores[schema.name] = store
            stores[schema.name].deserialize_cdr(message.data, schema.name)
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
    print(json.dumps(counts))
    for error in errors:
        print(error, file=sys.stderr)
    return 1 if errors or not counts else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
