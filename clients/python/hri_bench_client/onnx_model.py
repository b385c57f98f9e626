"""An intent model in the bench's ONNX contract run through onnxruntime: input ``[batch, 15,
58]`` raw features, output ``[batch, 15]`` per frame (the last frame's value is the
probability) or ``[batch]`` / ``[batch, 1]`` per window."""

from __future__ import annotations

import numpy as np

from .wire import FEATURE_DIM, WINDOW


class OnnxWindowModel:
    """A window model (see :data:`hri_bench_client.rule.WindowModel`) on onnxruntime."""

    def __init__(self, path: str, threads: int = 2):
        import onnxruntime  # optional dependency: pip install hri-bench-client[onnx]

        options = onnxruntime.SessionOptions()
        # Two intra-op threads, as the bench's own intent node runs its ONNX models.
        options.intra_op_num_threads = threads
        options.inter_op_num_threads = 1
        self.path = path
        self.session = onnxruntime.InferenceSession(
            path, options, providers=["CPUExecutionProvider"]
        )
        inputs = self.session.get_inputs()
        if len(inputs) != 1:
            # The bench's own intent node also feeds a second input, `boxes` (the track's box
            # per frame); this client feeds the features only.
            raise ValueError(
                f"{path}: {len(inputs)} inputs ({', '.join(i.name for i in inputs)}); this client"
                " feeds one, [batch, 15, 58] features (run a model that reads boxes with the"
                " bench's own intent node: hri-bench run --model FILE)"
            )
        self.input = inputs[0].name
        # A zero window checks the output shape now, not on the first person.
        self(np.zeros((WINDOW, FEATURE_DIM), dtype=np.float32))

    def __call__(self, window: np.ndarray) -> float:
        (output,) = self.session.run(None, {self.input: window[np.newaxis].astype(np.float32)})[:1]
        if output.shape == (1, WINDOW):
            return float(output[0, WINDOW - 1])
        if output.shape in ((1,), (1, 1)):
            return float(output.reshape(-1)[0])
        raise ValueError(
            f"{self.path}: output shape {list(output.shape)}, expected [batch, {WINDOW}] (per frame)"
            " or [batch] / [batch, 1] (per window)"
        )
