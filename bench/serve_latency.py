"""Policy-server overhead: round-trip latency per action chunk vs in-process inference.

Same checkpoint, same machine, same observation: `RobotPolicy.infer` called directly, then the
same request through `morphformer serve`'s PolicyServer on loopback with the real openpi client
(msgpack-numpy encoding, websocket framing, request validation, reply decoding). Prints the
median of each (calls interleaved, so load from other processes hits both alike), their
difference, and the transport part alone (round trip minus the server's own `infer_ms`: encoding,
framing, validation, decoding). Target: overhead <= 10 ms on loopback.

Without `--checkpoint`, trains a 1-step checkpoint of `--preset` (default `small`, 64x64 images)
on a random panda dataset in a temporary folder: latency does not depend on the weights' values.

    OMP_NUM_THREADS=1 python bench/serve_latency.py [--preset small|tiny] [--checkpoint DIR] [--requests 30] [--json]
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("HF_HUB_OFFLINE", "1")

import argparse
import json
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

TARGET_OVERHEAD_MS = 10.0
TASK = "put the cube in the bowl"


def one_step_checkpoint(preset: str, root: Path) -> Path:
    from morphformer.model.configuration import get_config
    from morphformer.testing.checkpoints import random_checkpoint

    return random_checkpoint(root, tasks=(TASK,), model=get_config(preset, "kt_mix_film"))


def timed_ms(call) -> tuple[float, object]:
    start = time.perf_counter()
    out = call()
    return (time.perf_counter() - start) * 1e3, out


def measure(checkpoint: str, repeats: int) -> dict:
    from openpi_client.websocket_client_policy import WebsocketClientPolicy

    from morphformer.serve.server import policy_server_for

    server = policy_server_for(checkpoint, device="cpu")
    (served_embodiment,) = server.embodiments.values()  # the bench's checkpoints drive one robot
    size = server.policy.transform.image_size
    rng = np.random.default_rng(0)
    images = {cam: rng.integers(0, 256, (size, size, 3), dtype=np.uint8) for cam in served_embodiment.spec.cameras}
    state = rng.normal(size=served_embodiment.spec.state_dim).astype(np.float32)
    obs = {"state": state, "images": images, "task": TASK}
    request = {
        "observation/state": state,
        "prompt": TASK,
        **{f"observation/images/{c}": im for c, im in images.items()},
    }
    in_process, served, transport = [], [], []
    with server.running() as address:
        client = WebsocketClientPolicy(*address)
        client.infer(request), server.policy.infer(obs)  # warm-up
        for _ in range(repeats):  # interleaved, so load from other processes hits both alike
            in_process.append(timed_ms(lambda: server.policy.infer(obs))[0])
            round_trip, reply = timed_ms(lambda: client.infer(request))
            served.append(round_trip)
            transport.append(round_trip - reply["server_timing"]["infer_ms"])
        client._ws.close()
    in_process, served, transport = (statistics.median(x) for x in (in_process, served, transport))
    return {
        "checkpoint": checkpoint,
        "action_shape": list(served_embodiment.action_shape),
        "image_size": size,
        "repeats": repeats,
        "in_process_ms": round(in_process, 2),
        "served_round_trip_ms": round(served, 2),
        "overhead_ms": round(served - in_process, 2),
        "transport_ms": round(transport, 2),
        "target_overhead_ms": TARGET_OVERHEAD_MS,
        "load_average_1min": round(os.getloadavg()[0], 2),
        "cpus": os.cpu_count(),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--preset", default="small", choices=("tiny", "small"))
    parser.add_argument(
        "--checkpoint", default=None, help="a checkpoint folder (default: a fresh 1-step one of --preset)"
    )
    parser.add_argument("--requests", type=int, default=30)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        checkpoint = args.checkpoint or str(one_step_checkpoint(args.preset, Path(tmp)))
        result = measure(checkpoint, args.requests)
    if args.json:
        print(json.dumps(result))
        return
    print(
        f"checkpoint {result['checkpoint']} (actions {result['action_shape']}, {result['image_size']}px images, CPU; load average {result['load_average_1min']} on {result['cpus']} CPUs)"
    )
    print(f"in-process infer      {result['in_process_ms']:8.2f} ms (median of {args.requests}, interleaved)")
    print(f"served round trip     {result['served_round_trip_ms']:8.2f} ms (openpi client, loopback)")
    print(f"  of which transport    {result['transport_ms']:8.2f} ms (round trip minus the server's own infer_ms)")
    verdict = "within" if result["overhead_ms"] <= TARGET_OVERHEAD_MS else "OVER"
    print(f"overhead              {result['overhead_ms']:8.2f} ms ({verdict} the {TARGET_OVERHEAD_MS:.0f} ms target)")


if __name__ == "__main__":
    main()
