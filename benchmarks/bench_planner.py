"""Latency of each sub-task of the embedded planner on this CPU, in-process and over gRPC.

    MUJOCO_GL=egl python benchmarks/bench_planner.py [--scenes 10] [--repeats 3] [--grpc]

Head images are emulator renders (640×480) of unseen-objects scenes with the empty-table picture set; prompts
vary per scene so the embedding cache does not hide the text encoder (after the first call a prompt's
embedding is cached, as it is in a long-horizon task). Prints p50 and p90 per sub-task in milliseconds.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from dexgrasp_client.errors import FailedPrecondition

from services.planner import evaluation
from services.planner.core import Planner
from services.planner.embedded_backend import EmbeddedBackend
from services.planner.embedding import Embedder
from services.planner.workspace import DEFAULT_WORKSPACE
from sim_robot.emulator import Emulator
from sim_robot.splits import generate

PROMPTS = ("Clear the table", "Grasp all bottles", "Grasp all green objects", "Grasp all food")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", type=int, default=10)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--grpc", action="store_true", help="also time the calls through a served planner")
    args = parser.parse_args()

    embedder = Embedder()
    times: dict[str, list[float]] = {k: [] for k in ("propose", "ground", "verify", "check_completion")}
    remote: dict[str, list[float]] = {k: [] for k in times}
    for k, scene in enumerate(generate("unseen-objects", args.scenes, 7)):
        with Emulator(scene) as emu:
            head, wrist = emu.render("head"), emu.render("wrist")
            planner = Planner(EmbeddedBackend(DEFAULT_WORKSPACE, background=evaluation._empty_table(emu),
                                              embedder=embedder), DEFAULT_WORKSPACE)
        prompt = PROMPTS[k % len(PROMPTS)]
        description = scene.objects[0].description
        calls = {
            "propose": lambda: planner.propose(prompt, head, head),
            "ground": lambda: planner.ground(f"Grasp the {description}.", head),
            "verify": lambda: planner.verify(f"Grasp the {description}.", head, wrist),
            "check_completion": lambda: planner.check_completion(prompt, head, head),
        }
        targets = [("local", calls, times)]
        if args.grpc:
            from dexgrasp_client.planner import PlannerClient
            from services.common.process import RunningService
            from services.common.process import ServiceParts
            from services.planner.grpc_service import SERVICE_NAMES, add_to_server
            from services.planner.service import Settings

            running = RunningService(Settings(grpc_port=0, http_port=0), ServiceParts(
                "planner", SERVICE_NAMES, lambda server: add_to_server(server, planner)))
            client = PlannerClient(running.grpc_target)
            targets.append(("grpc", {
                "propose": lambda: client.propose(prompt, head, head),
                "ground": lambda: client.ground(f"Grasp the {description}.", head),
                "verify": lambda: client.verify(f"Grasp the {description}.", head, wrist),
                "check_completion": lambda: client.check_completion(prompt, head, head)}, remote))
        for _, fns, store in targets:
            for name, fn in fns.items():
                for _ in range(args.repeats):
                    start = time.perf_counter()
                    try:
                        fn()
                    except FailedPrecondition:  # a prompt for a colour the scene lacks is refused: an answer too
                        pass
                    store[name].append((time.perf_counter() - start) * 1e3)
        if args.grpc:
            client.close()
            running.grpc.stop(0)

    for label, store in (("in-process", times), ("gRPC", remote)):
        if not any(store.values()):
            continue
        print(f"embedded planner, {label}, {args.scenes} scenes × {args.repeats} calls (ms):")
        for name, values in store.items():
            print(f"  {name:17s} p50 {statistics.median(values):7.1f}   p90 {np.percentile(values, 90):7.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
