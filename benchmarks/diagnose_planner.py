"""How much of the embedded planner's proposal and completion misses come from its category guesses?

    python benchmarks/diagnose_planner.py --split unseen-objects --count 30 --seed 0

Runs the proposal / completion evaluation of `dexgrasp eval planner` twice on the same scenes: as shipped, and
with each detection's category probabilities replaced by the truth (the category of the object whose pixels it
holds most, from the emulator's segmentation of the same head frame). Everything else — detection, colour,
language, grasp order, the completion rule — is the shipped code, so the second run is the ceiling that better
category recognition alone could reach. Prints both runs' accuracies, overall and per prompt.
"""

from __future__ import annotations

import argparse
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402

from services.cli.eval_planner import DEFAULT_PROMPTS  # noqa: E402
from services.planner import evaluation  # noqa: E402
from services.planner.core import Planner  # noqa: E402
from services.planner.embedded_backend import EmbeddedBackend  # noqa: E402
from services.planner.embedding import Embedder  # noqa: E402
from services.planner.workspace import DEFAULT_WORKSPACE  # noqa: E402
from sim_robot.emulator import Emulator  # noqa: E402
from sim_robot.splits import SPLIT_NAMES, generate  # noqa: E402


class _LastHeadFrame:
    """The emulator behind the most recent head RGB render and that frame's segmentation: the evaluation renders
    the head camera, then asks the planner about that very frame."""

    emulator: Emulator | None = None
    segmentation: np.ndarray | None = None

    @classmethod
    def install(cls) -> None:
        render = Emulator.render

        def recording(self: Emulator, camera: str, kind: str = "rgb") -> np.ndarray:
            out = render(self, camera, kind)
            if camera == "head" and kind == "rgb":
                cls.emulator, cls.segmentation = self, render(self, "head", "segmentation")
            return out

        Emulator.render = recording


class TrueCategories(EmbeddedBackend):
    """The embedded backend, told the true category of every object it detects."""

    def _seen(self, image: np.ndarray):
        objects = super()._seen(image)
        emu, seg = _LastHeadFrame.emulator, _LastHeadFrame.segmentation
        categories = {o.name: o.category for o in emu.scene.objects}
        for obj in objects:
            ids, counts = np.unique(seg[obj.mask], return_counts=True)
            held = ids >= 0
            if held.any():
                truth = categories[emu.object_names[int(ids[held][counts[held].argmax()])]]
                obj.category_probs = {c: float(c == truth) for c in obj.category_probs}
        return objects


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--split", default="unseen-objects", choices=list(SPLIT_NAMES))
    ap.add_argument("--count", type=int, default=30)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    _LastHeadFrame.install()
    scenes = generate(args.split, args.count, args.seed)
    prompts = evaluation.load_prompts(DEFAULT_PROMPTS)
    embedder = Embedder()
    reports = {}
    for name, backend in (("shipped", EmbeddedBackend), ("true categories", TrueCategories)):
        def make_planner(background, backend=backend):
            return Planner(backend(DEFAULT_WORKSPACE, background=background, embedder=embedder), DEFAULT_WORKSPACE)

        reports[name] = evaluation.run(scenes, ["proposal"], make_planner, prompts=prompts)["aggregated"]
    print(f"{args.split}, {args.count} scenes, seed {args.seed}: proposal / completion accuracy")
    for name, agg in reports.items():
        print(f"  {name:16s} {agg['all']['proposal_accuracy']:.3f} / {agg['all']['completion_accuracy']:.3f}")
    for prompt in reports["shipped"]["per_prompt"]:
        cells = "   ".join(f"{r['per_prompt'][prompt]['proposal_accuracy']:.2f} / "
                           f"{r['per_prompt'][prompt]['completion_accuracy']:.2f}" for r in reports.values())
        print(f"  {prompt[:52]:52s} {cells}")


if __name__ == "__main__":
    main()
