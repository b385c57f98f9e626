"""``python -m hri_bench_client intent --model M.onnx --connect ENDPOINT --run-id ID``: an ONNX
model in the bench's intent contract as a run's external intent node."""

from __future__ import annotations

import argparse
import sys


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="hri_bench_client", description=__doc__)
    commands = parser.add_subparsers(dest="command", required=True)
    intent = commands.add_parser("intent", help="serve an ONNX intent model as the intent node")
    intent.add_argument("--model", required=True, help="ONNX file: [batch, 15, 58] -> [batch, 15]")
    intent.add_argument("--connect", help="the runner's endpoint, e.g. tcp/127.0.0.1:7447")
    intent.add_argument(
        "--bus-config", help="a Zenoh JSON5 file (TLS, a router) read before the bench's defaults"
    )
    intent.add_argument("--run-id", required=True, help="the runner's run id")
    intent.add_argument("--tau", type=float, default=0.5, help="threshold τ (default 0.5)")
    intent.add_argument("--k-run", type=int, default=7, help="consecutive frames ≥ τ (default 7)")
    intent.add_argument("--threads", type=int, default=2, help="onnxruntime intra-op threads")
    args = parser.parse_args(argv)
    if args.connect is None and args.bus_config is None:
        parser.error("give --connect ENDPOINT or --bus-config FILE")

    from .node import IntentNode
    from .onnx_model import OnnxWindowModel

    try:
        model = OnnxWindowModel(args.model, threads=args.threads)
    except Exception as error:  # a missing file, onnxruntime's own errors, a wrong shape
        print(f"hri_bench_client: {args.model}: {error}", file=sys.stderr)
        return 2
    try:
        node = IntentNode(
            model,
            args.connect,
            args.run_id,
            tau=args.tau,
            k_run=args.k_run,
            config_file=args.bus_config,
        )
    except Exception as error:  # a bad rule, a bad --bus-config file, zenoh's own errors
        where = args.bus_config or args.connect
        print(f"hri_bench_client: joining {where}: {error}", file=sys.stderr)
        return 2
    where = args.connect or args.bus_config
    print(f"node intent (python) connected to {where} (run {args.run_id})", file=sys.stderr)
    node.serve()
    return 0


if __name__ == "__main__":
    sys.exit(main())
