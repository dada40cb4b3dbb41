"""Scene generators for the paper's evaluation protocol (§5.1, §5.3) and for training data.

`generate(split, count, seed)` is deterministic: scene i depends only on (split, seed, i), so a longer run
extends a shorter one. Targets cycle through a seeded permutation of the split's object pool, so over
len(pool) × (number of conditions) scenes every pool object is the target once under every condition; with
360 unseen-objects scenes each of the 360 unseen objects is grasped once, as in the paper.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from sim_robot import library
from sim_robot.backgrounds import TRAIN_BACKGROUND, UNSEEN_BACKGROUNDS
from sim_robot.lighting import TRAIN_LIGHTING, UNSEEN_LIGHTINGS
from sim_robot.scene import WORKSPACE_X, WORKSPACE_Y, Pose, Scene, SceneObject
from sim_robot.scene_errors import SceneError, unknown_name

PLACEMENT_MARGIN = 0.02  # minimum gap between two objects' bounding circles [m]
_TRIES_PER_OBJECT = 60
_CANDIDATES_PER_SLOT = 3  # distractors tried per wanted slot before a scene settles for fewer objects

Pool = Literal["seen", "unseen", "unseen_subset"]


@dataclass(frozen=True)
class SplitRule:
    name: str
    description: str
    pool: Pool
    backgrounds: tuple[str, ...]
    lightings: tuple[str, ...]
    clutter: tuple[int, int]  # inclusive range of objects per scene, target included
    single: bool = False  # one object at one of SINGLE_LOCATIONS (the paper's single-object protocol)

    @property
    def conditions(self) -> tuple[tuple[str, str], ...]:
        """(background, lighting) pairs, cycled scene by scene."""
        return tuple((b, li) for b in self.backgrounds for li in self.lightings)


SPLITS: dict[str, SplitRule] = {
    r.name: r
    for r in (
        SplitRule("train", "seen objects in clutter, white table, white light", "seen",
                  (TRAIN_BACKGROUND,), (TRAIN_LIGHTING,), (3, 8)),
        SplitRule("unseen-objects", "each unseen object grasped once from ~6-object clutter, white table and light",
                  "unseen", (TRAIN_BACKGROUND,), (TRAIN_LIGHTING,), (5, 7)),
        SplitRule("unseen-backgrounds", "subset S in ~6-object clutter on each unseen background, white light",
                  "unseen_subset", UNSEEN_BACKGROUNDS, (TRAIN_LIGHTING,), (5, 7)),
        SplitRule("unseen-lightings", "subset S in ~6-object clutter under each unseen lighting, white table",
                  "unseen_subset", (TRAIN_BACKGROUND,), UNSEEN_LIGHTINGS, (5, 7)),
        SplitRule("single-seen", "one seen object at one of five table locations", "seen",
                  (TRAIN_BACKGROUND,), (TRAIN_LIGHTING,), (1, 1), single=True),
        SplitRule("single-unseen", "one unseen object at one of five table locations", "unseen",
                  (TRAIN_BACKGROUND,), (TRAIN_LIGHTING,), (1, 1), single=True),
    )
}  # fmt: skip
SPLIT_NAMES: tuple[str, ...] = tuple(SPLITS)

_CX, _CY = (WORKSPACE_X[0] + WORKSPACE_X[1]) / 2, (WORKSPACE_Y[0] + WORKSPACE_Y[1]) / 2
_DX, _DY = (WORKSPACE_X[1] - WORKSPACE_X[0]) / 4, (WORKSPACE_Y[1] - WORKSPACE_Y[0]) / 4
# The workspace centre and the centres of its four quarters [m].
SINGLE_LOCATIONS: tuple[tuple[float, float], ...] = (
    (_CX, _CY), (_CX - _DX, _CY - _DY), (_CX - _DX, _CY + _DY), (_CX + _DX, _CY - _DY), (_CX + _DX, _CY + _DY),
)  # fmt: skip


def get_split(name: str) -> SplitRule:
    try:
        return SPLITS[name]
    except KeyError:
        raise unknown_name("split", name, SPLIT_NAMES) from None


def pool(name: Pool) -> tuple[SceneObject, ...]:
    return {"seen": library.seen_objects, "unseen": library.unseen_objects, "unseen_subset": library.unseen_subset}[
        name
    ]()


def _clear(x: float, y: float, r: float, placed: list[SceneObject], margin: float) -> bool:
    return all(
        math.hypot(x - o.pose.x, y - o.pose.y) >= r + o.footprint_radius + margin - 1e-9 for o in placed
    )


def _try_place(
    obj: SceneObject, placed: list[SceneObject], rng: np.random.Generator, at: tuple[float, float] | None = None
) -> SceneObject | None:
    """A copy of obj at a free spot (object centre inside the workspace), or None after bounded tries."""
    r = obj.footprint_radius
    for _ in range(1 if at is not None else _TRIES_PER_OBJECT):
        x, y = at if at is not None else (rng.uniform(*WORKSPACE_X), rng.uniform(*WORKSPACE_Y))
        x, y = round(float(x), 4), round(float(y), 4)
        if _clear(x, y, r, placed, PLACEMENT_MARGIN):
            yaw = round(float(rng.uniform(-math.pi, math.pi)), 3)
            return obj.model_copy(update={"pose": Pose(x=x, y=y, yaw=yaw)})
    return None


def make_scene(rule: SplitRule, seed: int, index: int, order: np.ndarray, objects: tuple[SceneObject, ...]) -> Scene:
    """Scene `index` of split `rule`: its condition, target and clutter follow from (seed, index) alone."""
    conditions = rule.conditions
    background, lighting = conditions[index % len(conditions)]
    round_ = index // len(conditions)  # how many times the target cycle has gone round this condition
    target = objects[int(order[round_ % len(objects)])]
    rng = np.random.default_rng([seed, SPLIT_NAMES.index(rule.name), index])

    at = SINGLE_LOCATIONS[(round_ // len(objects)) % len(SINGLE_LOCATIONS)] if rule.single else None
    first = _try_place(target, [], rng, at=at)
    if first is None:
        raise SceneError(f"cannot place target {target.name!r} in split {rule.name!r}")
    placed = [first]
    wanted = int(rng.integers(rule.clutter[0], rule.clutter[1] + 1))
    if wanted > 1:
        # Distractors with the target's (or each other's) description would make the language ambiguous.
        for idx in rng.permutation(len(objects))[: _CANDIDATES_PER_SLOT * wanted]:
            if len(placed) >= wanted:
                break
            cand = objects[int(idx)]
            if any(cand.name == o.name or cand.description == o.description for o in placed):
                continue
            moved = _try_place(cand, placed, rng)
            if moved is not None:
                placed.append(moved)
    order_on_table = [placed[0]] + sorted(placed[1:], key=lambda o: o.name)
    return Scene(
        id=f"{rule.name}-s{seed}-{index:04d}",
        split=rule.name,
        objects=order_on_table,
        target=target.name,
        background=background,
        lighting=lighting,
    )


def generate(split: str, count: int, seed: int = 0) -> list[Scene]:
    """`count` scenes of `split`, deterministic in (split, count, seed)."""
    rule = get_split(split)
    if count < 0:
        raise SceneError(f"count must be >= 0, got {count}")
    objects = pool(rule.pool)
    order = np.random.default_rng([seed, SPLIT_NAMES.index(rule.name)]).permutation(len(objects))
    return [make_scene(rule, seed, i, order, objects) for i in range(count)]


def main(argv: list[str] | None = None) -> int:
    """`python -m sim_robot.splits SPLIT COUNT [--seed N] [-o FILE]`: write generated scenes to a file."""
    import argparse

    from sim_robot.scene import save_scenes, scenes_to_data

    parser = argparse.ArgumentParser(prog="python -m sim_robot.splits", description=main.__doc__)
    parser.add_argument("split", help=f"one of: {', '.join(SPLIT_NAMES)}")
    parser.add_argument("count", type=int)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("-o", "--out", help="a .json/.yaml file; standard output (JSON) when absent")
    args = parser.parse_args(argv)
    try:
        scenes = generate(args.split, args.count, args.seed)
    except SceneError as err:
        parser.error(str(err))
    if args.out:
        save_scenes(scenes, args.out)
    else:
        import json

        print(json.dumps(scenes_to_data(scenes), indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
