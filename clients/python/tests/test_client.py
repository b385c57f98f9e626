"""Unit tests of the client's logic, without a bus: the decision rule, the window, the wire and
the tasks, against what the bench's own intent node does (intent/src/detector.rs,
src/running/onnx_intent.rs, src/wire/topics.rs)."""

import unittest

import numpy as np

from hri_bench_client import (
    DecisionRule,
    FeatureWindow,
    Frame,
    IntentTask,
    PerceptionIntentTask,
    Person,
    TrackDetector,
    WireError,
    decode_frame,
    encode_frame,
)


class RuleTest(unittest.TestCase):
    def test_a_decision_needs_k_run_frames_after_the_warm_up(self):
        rule = DecisionRule(tau=0.5, k_run=3, window=15)
        detector = TrackDetector(rule)
        states = [detector.update(0.9) for _ in range(20)]
        # Frames 1..14 are the warm-up: no probability, no run.
        self.assertTrue(all(s.probability is None and s.run == 0 for s in states[:14]))
        self.assertEqual([s.run for s in states[14:17]], [1, 2, 3])
        self.assertEqual([s.decided for s in states[14:17]], [False, False, True])
        self.assertEqual([s.first_decision for s in states[16:18]], [True, False])

    def test_a_frame_below_tau_ends_the_run_and_tau_itself_counts(self):
        detector = TrackDetector(DecisionRule(tau=0.5, k_run=2, window=2))
        runs = [detector.update(p).run for p in [0.9, 0.5, 0.5, 0.49, 0.7, None, 0.8]]
        self.assertEqual(runs, [0, 1, 2, 0, 1, 0, 1])

    def test_bad_settings_are_refused(self):
        with self.assertRaises(ValueError):
            DecisionRule(tau=1.5)
        with self.assertRaises(ValueError):
            DecisionRule(k_run=16)


class WindowTest(unittest.TestCase):
    def test_the_first_frame_is_repeated_in_front_until_the_window_fills(self):
        window = FeatureWindow()
        first = window.push(np.full(58, 1.0))
        self.assertTrue(np.all(first == 1.0))
        second = window.push(np.full(58, 2.0))
        self.assertTrue(np.all(second[:14] == 1.0) and np.all(second[14] == 2.0))
        for value in range(3, 20):
            last = window.push(np.full(58, float(value)))
        self.assertEqual(list(last[:, 0]), [float(v) for v in range(5, 20)])
        with self.assertRaises(ValueError):
            window.push(np.zeros(57))


class WireTest(unittest.TestCase):
    def test_a_frame_survives_encoding_and_bad_ones_are_refused(self):
        image = np.arange(4 * 3 * 3, dtype=np.uint8).reshape(3, 4, 3)
        data = encode_frame(41, 2_733_333_333, image)
        self.assertEqual(len(data), 32 + 36)
        frame = decode_frame(data)
        self.assertEqual((frame.frame, frame.time_ns), (41, 2_733_333_333))
        self.assertTrue(np.array_equal(frame.image, image))
        for bad, reason in [
            (data[:31], "shorter than the 32-byte header"),
            (b"X" + data[1:], "bad magic"),
            (data[:4] + b"\x09\x00" + data[6:], "wire version 9"),
            (data[:-1], "35 bytes of pixels"),
        ]:
            with self.assertRaises(WireError) as caught:
                decode_frame(bad)
            self.assertIn(reason, str(caught.exception))


class SessionConfigTest(unittest.TestCase):
    def test_no_scouting_and_no_listener_unless_the_users_file_says_so(self):
        import json
        import os
        import tempfile

        from hri_bench_client import session_config

        plain = session_config(connect=["tcp/127.0.0.1:7447"])
        self.assertEqual(json.loads(plain.get_json("scouting/multicast/enabled")), False)
        self.assertEqual(json.loads(plain.get_json("scouting/gossip/enabled")), False)
        self.assertEqual(json.loads(plain.get_json("listen/endpoints")), [])
        self.assertEqual(json.loads(plain.get_json("mode")), "peer")
        path = os.path.join(tempfile.mkdtemp(), "zenoh.json5")
        with open(path, "w") as file:
            file.write("{ mode: 'client', connect: { endpoints: ['tcp/127.0.0.1:7448'] },"
                       " scouting: { gossip: { enabled: true } } }")
        mine = session_config(config_file=path)
        self.assertEqual(json.loads(mine.get_json("mode")), "client")
        self.assertEqual(json.loads(mine.get_json("scouting/gossip/enabled")), True)
        self.assertEqual(json.loads(mine.get_json("scouting/multicast/enabled")), False)
        self.assertEqual(json.loads(mine.get_json("listen/endpoints")), [])
        self.assertEqual(json.loads(mine.get_json("connect/endpoints")), ["tcp/127.0.0.1:7448"])


class TaskTest(unittest.TestCase):
    def test_the_intent_task_reads_each_track_apart_and_resets(self):
        seen = []

        def model(window):
            seen.append(window.copy())
            return float(window[-1, 0])

        task = IntentTask(model, DecisionRule(tau=0.5, k_run=1, window=15))

        def people(frame, values):
            return {
                "version": 2,
                "frame": frame,
                "time_ns": 0,
                "people": [
                    {"track_id": t, "box": [1, 2, 3, 4], "features": [v] * 58} for t, v in values
                ],
            }

        for frame in range(15):
            state = task.step(people(frame, [(1, 0.9), (2, 0.1)]))
        self.assertEqual(state["frame"], 14)
        self.assertEqual([t["decided"] for t in state["tracks"]], [True, False])
        self.assertEqual(state["tracks"][0]["probability"], float(np.float32(0.9)))
        self.assertEqual(state["tracks"][0]["box"], [1.0, 2.0, 3.0, 4.0])
        task.reset()
        state = task.step(people(15, [(1, 0.9)]))
        self.assertIsNone(state["tracks"][0]["probability"])
        with self.assertRaises(WireError):
            task.step({**people(16, []), "version": 1})

    def test_the_perception_task_scores_its_own_boxes(self):
        task = PerceptionIntentTask(
            lambda frame: [Person(7, [10, 20, 30, 40], 0.8)], DecisionRule(k_run=1, window=1)
        )
        frame = Frame(frame=3, time_ns=99, image=np.zeros((2, 2, 3), dtype=np.uint8))
        perceived, intent = task.step(frame)
        self.assertEqual((perceived["frame"], perceived["people"]), (3, []))
        self.assertEqual(intent["tracks"][0]["track_id"], 7)
        self.assertTrue(intent["tracks"][0]["first_decision"])


if __name__ == "__main__":
    unittest.main()
