"""Fit the embedded planner's category model on the seen objects: `python -m services.planner.fit_categories`.

Renders `--scenes` train-split scenes (seen objects only, white table and light), runs the planner's own
detector on each head image (with the empty-table picture, as at set-up), labels each detection with the
category of the object it overlaps (IoU ≥ 0.5), fits the model's views (`categories.VIEWS`) on three quarters of
the scenes and reports accuracy on the rest, then refits on all and writes `data/categories.json` with each
category's words (its seen members' nouns and attributes). Unseen objects never enter the fit.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from .categories import FEATURE_NAMES, MODEL_PATH, VIEWS, CategoryModel, Softmax


def collect(count: int, seed: int):
    from sim_robot import library
    from sim_robot.emulator import Emulator
    from sim_robot.splits import generate

    from . import evaluation
    from .language import np_iou
    from .scene_vision import SceneVision
    from .workspace import DEFAULT_WORKSPACE, crop_to_workspace

    feats, labels, groups = [], [], []
    for k, scene in enumerate(generate("train", count, seed)):
        with Emulator(scene) as emu:
            head = crop_to_workspace(emu.render("head"), DEFAULT_WORKSPACE)
            truth = evaluation._truth_boxes(emu)
            vision = SceneVision(DEFAULT_WORKSPACE, evaluation._empty_table(emu))
        by_name = {o.name: o for o in scene.objects}
        for obj in vision.objects(head):
            best = max(truth, key=lambda n: np_iou(obj.box, truth[n]), default=None)
            if best is not None and np_iou(obj.box, truth[best]) >= 0.5:
                feats.append(obj.features)
                labels.append(by_name[best].category)
                groups.append(k)
    members: dict[str, dict[str, set[str]]] = {}  # category → noun → words
    for o in library.seen_objects():
        noun = o.description.split(" ", 1)[-1]  # drop the colour word
        members.setdefault(o.category, {}).setdefault(noun, set()).update(
            [noun, o.category.replace("_", " "), *o.attributes])
    return np.array(feats), labels, np.array(groups), {
        c: [", ".join(sorted(w)) for _, w in sorted(nouns.items())] for c, nouns in members.items()}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m services.planner.fit_categories")
    p.add_argument("--scenes", type=int, default=120)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default=str(MODEL_PATH))
    args = p.parse_args(argv)
    x, names, groups, members = collect(args.scenes, args.seed)
    categories = tuple(sorted(set(names)))
    y = np.array([categories.index(n) for n in names])
    columns = [tuple(FEATURE_NAMES.index(f) for f in view) for view in VIEWS]
    train = groups < int(0.75 * args.scenes)
    probe = CategoryModel(categories, members, tuple(Softmax.fit(c, x[train], y[train], len(categories))
                                                     for c in columns), {})
    held = float((probe.probabilities(x[~train]).argmax(1) == y[~train]).mean())
    views = tuple(Softmax.fit(c, x, y, len(categories)) for c in columns)
    fitted = float((CategoryModel(categories, members, views, {}).probabilities(x).argmax(1) == y).mean())
    model = CategoryModel(categories, members, views,
                          {"fit": round(fitted, 4), "held_out_seen_scenes": round(held, 4), "detections": len(y)})
    with open(args.out, "w") as f:
        f.write(model.to_json() + "\n")
    print(f"{len(y)} detections of {len(categories)} categories; accuracy fit {fitted:.3f}, held-out scenes {held:.3f}"
          f" → {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
