"""How well each way of verifying a grasp tells a held object from an empty hand: the planner's wrist view and
the hand's own joints (the orchestrator's `held_shortfall`, which decides once the joints have stopped).

    python benchmarks/verification_sources.py --split unseen-lightings --count 30 --seed 0

For each scene the scripted expert grasps its target and lifts it; then the hand opens (the object falls) and
closes again on nothing, in the air. In both states it prints how far the measured hand joints stopped short of
the commanded ones (`services.orchestrator.loop.hand_shortfall`, a share of their ranges) and whether the embedded planner's
`verify` says held. Prints the shortfall's range for each state and each source's accuracy.
"""

from __future__ import annotations

import argparse
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402

from services.orchestrator.loop import LoopSettings, hand_shortfall  # noqa: E402
from services.planner.core import Planner  # noqa: E402
from services.planner.embedded_backend import EmbeddedBackend  # noqa: E402
from services.planner.workspace import DEFAULT_WORKSPACE  # noqa: E402
from sim_robot.emulator import Emulator  # noqa: E402
from sim_robot.expert import run_episode  # noqa: E402
from sim_robot.spec import ROBOT  # noqa: E402
from sim_robot.splits import SPLIT_NAMES, generate  # noqa: E402

SETTLE_STEPS = 20  # control steps for the hand to close again on nothing


def shortfall(emu: Emulator) -> float:
    hand = ROBOT.hand_slice
    return hand_shortfall(emu.last_action()[hand], emu.state()[hand], (ROBOT.upper - ROBOT.lower)[hand])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--split", default="unseen-lightings", choices=list(SPLIT_NAMES))
    ap.add_argument("--count", type=int, default=30)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    planner = Planner(EmbeddedBackend(DEFAULT_WORKSPACE), DEFAULT_WORKSPACE)
    threshold = LoopSettings.held_shortfall
    rows: list[tuple[bool, float, bool]] = []  # (held, shortfall, the wrist view says held)
    for scene in generate(args.split, args.count, args.seed):
        with Emulator(scene) as emu:
            target = scene.target
            instruction = f"Grasp the {next(o.description for o in scene.objects if o.name == target)}."
            run_episode(emu, target, args.seed, hold_seconds=1.0)
            held = emu.ground_truth()[target].in_hand
            rows.append((held, shortfall(emu),
                         planner.verify(instruction, emu.render("head"), emu.render("wrist")).success))
            if held:
                closed = emu.last_action()
                emu.drop_from_hand()
                for _ in range(SETTLE_STEPS):
                    emu.step(closed)
                rows.append((emu.ground_truth()[target].in_hand, shortfall(emu),
                             planner.verify(instruction, emu.render("head"), emu.render("wrist")).success))
    for state, label in ((True, "held after the lift"), (False, "closed on nothing")):
        short = np.array([r[1] for r in rows if r[0] == state])
        if len(short):
            print(f"{label}: {len(short)} cases, shortfall min {short.min():.3f} median {np.median(short):.3f} "
                  f"max {short.max():.3f}")
    truth = np.array([r[0] for r in rows])
    by_hand = np.array([r[1] >= threshold for r in rows])
    by_view = np.array([r[2] for r in rows])
    print(f"{args.split} seed {args.seed}, {len(rows)} cases: the wrist view right {np.mean(by_view == truth):.1%}, "
          f"the hand's joints (shortfall ≥ {threshold}; the orchestrator's verdict once they stop) "
          f"{np.mean(by_hand == truth):.1%}")


if __name__ == "__main__":
    main()
