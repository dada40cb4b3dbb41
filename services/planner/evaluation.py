"""The planner's benchmark on emulator scenes, ground truth from the emulator (paper Table 4 and App. D).

- grounding: every visible object of each scene gets an instruction from its description and place
  ("grasp the red soda can on the right"); correct when the box has IoU ≥ 0.5 with that object's box.
- proposal and completion: each prompt of a prompt file runs as a long-horizon task: the planner checks
  completion, proposes, grounds; the grounded object is taken off the table (as a successful grasp would),
  until the prompt is done. A proposal is correct when it grounds on an object the prompt selects that is
  still on the table; a completion check when it agrees with the ground truth.
- target completion: a one-object prompt for each scene's target, checked at the start, after the target was
  pushed a few centimetres (a failed grasp) and after it was taken away.
- verification: scripted grasps of each scene's target (`sim_robot.expert`), judged after the lift (held or
  not, per the emulator) and again after the hand drops the object.
Emulator imports stay inside functions: the planner core never loads MuJoCo.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterable

import numpy as np

from dexgrasp_client.errors import DexgraspError

from .core import Planner
from .language import np_iou
from .scene_vision import PLACE_BOUNDS

IOU_THRESHOLD = 0.5
MIN_VISIBLE_PIXELS = 150  # an object this small in the head image is too hidden to be named
OFF_TABLE = np.array([3.0, 3.0, -2.0])  # where removed objects go: out of every camera's view
VERIFY_HOLD_S = 1.0  # the hold test before judging (the paper's 20 s only matters for the controller)
PUSH_M = 0.06  # how far a failed grasp pushes the target in the one-object completion check
SETTLE_STEPS = 10  # control steps for a pushed object to settle
TASKS = ("grounding", "proposal", "target_completion", "verification")


@dataclass(frozen=True)
class PromptSpec:
    prompt: str
    select: dict[str, Any]

    def selects(self, obj) -> bool:
        filters = self.select.get("any_of", [self.select]) if self.select else [{}]
        return any(_matches(f, obj) for f in filters)


def _matches(flt: dict[str, Any], obj) -> bool:
    for key, want in flt.items():
        wants = set(want) if isinstance(want, list) else {want}
        if key == "attributes":
            if not wants & set(obj.attributes):
                return False
        elif key in ("name", "category", "color_name"):
            if getattr(obj, key) not in wants:
                return False
        else:
            raise ValueError(f"prompt filter field {key!r} unknown; valid: name, category, color_name, attributes")
    return True


def load_prompts(path: str | Path) -> list[PromptSpec]:
    data = json.loads(Path(path).read_text())
    return [PromptSpec(p["prompt"], p.get("select", {})) for p in data["prompts"]]


def condition(scene) -> str:
    return f"{scene.background}/{scene.lighting}"


def _truth_boxes(emu) -> dict[str, np.ndarray]:
    seg = emu.render("head", "segmentation")
    boxes = {}
    for i, name in enumerate(emu.object_names):
        ys, xs = np.nonzero(seg == i)
        if len(xs) >= MIN_VISIBLE_PIXELS:
            boxes[name] = np.array([xs.min(), ys.min(), xs.max() + 1, ys.max() + 1], dtype=np.float64)
    return boxes


def _empty_table(emu) -> np.ndarray:
    """The set-up picture of the empty table: every object moved out of view, rendered, and put back."""
    poses = {n: emu.object_pose(n) for n in emu.object_names}
    for k, name in enumerate(emu.object_names):
        emu.set_object_pose(name, OFF_TABLE + [k, 0, 0])
    image = emu.render("head")
    for name, (pos, quat) in poses.items():
        emu.set_object_pose(name, pos, quat)
    return image


def _place_words(box: np.ndarray, boxes: Iterable[np.ndarray]) -> str:
    xs = np.array([(b[0] + b[2]) / 2 for b in boxes])
    x = (box[0] + box[2]) / 2
    if np.ptp(xs) < 1:
        return ""
    f = (x - xs.min()) / np.ptp(xs)  # by thirds of the truth's spread, the planner's own place convention
    low, high = PLACE_BOUNDS
    return " on the right" if f > high else " on the left" if f < low else " in the middle"


def _matched(box: np.ndarray, boxes: dict[str, np.ndarray]) -> tuple[str | None, float]:
    best, score = None, 0.0
    for name, truth in boxes.items():
        iou = np_iou(box, truth)
        if iou > score:
            best, score = name, iou
    return (best if score >= IOU_THRESHOLD else None), score


PlannerFactory = Callable[[np.ndarray | None], Planner]


def eval_grounding(scene, make_planner: PlannerFactory, use_background: bool) -> list[dict]:
    from sim_robot.emulator import Emulator

    items = []
    with Emulator(scene) as emu:
        head = emu.render("head")
        boxes = _truth_boxes(emu)
        planner = make_planner(_empty_table(emu) if use_background else None)
        by_name = {o.name: o for o in scene.objects}
        for name, truth in boxes.items():
            instruction = f"Grasp the {by_name[name].description}{_place_words(truth, boxes.values())}."
            item = {"task": "grounding", "scene": scene.id, "condition": condition(scene), "object": name,
                    "instruction": instruction, "truth_box": truth.tolist()}
            try:
                out = planner.ground(instruction, head)
                iou = np_iou(out.box, truth)
                item.update(box=out.box.tolist(), iou=round(iou, 3), correct=iou >= IOU_THRESHOLD,
                            latency_ms=out.trace.latency_ms)
            except DexgraspError as exc:
                item.update(error=str(exc), correct=False)
            items.append(item)
    return items


def eval_long_horizon(scene, spec: PromptSpec, make_planner: PlannerFactory, use_background: bool,
                      max_steps: int = 8) -> list[dict]:
    from sim_robot.emulator import Emulator

    items = []
    with Emulator(scene) as emu:
        planner = make_planner(_empty_table(emu) if use_background else None)
        initial = emu.render("head")
        by_name = {o.name: o for o in scene.objects}
        on_table = set(_truth_boxes(emu))
        base = {"scene": scene.id, "condition": condition(scene), "prompt": spec.prompt}
        for step in range(max_steps + 1):
            current = emu.render("head")
            relevant = {n for n in on_table if spec.selects(by_name[n])}
            truth_done = not relevant
            try:
                out = planner.check_completion(spec.prompt, initial, current)
                items.append({**base, "task": "completion", "step": step, "truth": truth_done, "answer": out.done,
                              "correct": out.done == truth_done, "reasoning": out.reasoning,
                              "latency_ms": out.trace.latency_ms})
            except DexgraspError as exc:
                items.append({**base, "task": "completion", "step": step, "truth": truth_done, "error": str(exc),
                              "correct": False})
            if truth_done:
                break
            boxes = {n: b for n, b in _truth_boxes(emu).items() if n in on_table}
            item = {**base, "task": "proposal", "step": step, "relevant": sorted(relevant)}
            chosen = None
            try:
                proposal = planner.propose(spec.prompt, initial, current)
                grounding = planner.ground(proposal.instruction, current)
                chosen, iou = _matched(grounding.box, boxes)
                item.update(instruction=proposal.instruction, box=grounding.box.tolist(), object=chosen,
                            iou=round(iou, 3), correct=chosen in relevant,
                            latency_ms=proposal.trace.latency_ms + grounding.trace.latency_ms)
            except DexgraspError as exc:
                item.update(error=str(exc), correct=False)
            items.append(item)
            # The grasp happens: the proposed object leaves the table (a relevant one when the proposal missed,
            # so the task goes on and later steps are still measured).
            gone = chosen if chosen is not None else sorted(relevant)[0]
            emu.set_object_pose(gone, OFF_TABLE + [step, 1.0, 0.0])
            on_table.discard(gone)
    return items


def eval_target_completion(scene, make_planner: PlannerFactory, use_background: bool, seed: int) -> list[dict]:
    """A one-object prompt for the scene's target ("Grasp the red soda can."), checked at the start (not done),
    after a failed grasp pushed the target `PUSH_M` in a seeded direction (not done) and after it was taken
    away (done)."""
    from sim_robot.emulator import Emulator

    target = scene.target or scene.objects[0].name
    prompt = f"Grasp the {next(o.description for o in scene.objects if o.name == target)}."
    angle = np.random.default_rng(seed).uniform(0, 2 * np.pi)
    items = []
    with Emulator(scene) as emu:
        planner = make_planner(_empty_table(emu) if use_background else None)
        initial = emu.render("head")
        pos, quat = emu.object_pose(target)
        cases = [("start", initial, False)]
        emu.set_object_pose(target, pos + PUSH_M * np.array([np.cos(angle), np.sin(angle), 0.0]), quat)
        for _ in range(SETTLE_STEPS):
            emu.step(emu.last_action())
        cases.append(("pushed", emu.render("head"), False))
        emu.set_object_pose(target, OFF_TABLE)
        cases.append(("removed", emu.render("head"), True))
        for case, current, truth in cases:
            item = {"task": "target_completion", "scene": scene.id, "condition": condition(scene), "object": target,
                    "instruction": prompt, "case": case, "truth": truth}
            items.append(_judged(item, lambda: planner.check_completion(prompt, initial, current), "done"))
    return items


def eval_verification(scene, make_planner: PlannerFactory, seed: int) -> list[dict]:
    from sim_robot.emulator import Emulator
    from sim_robot.expert import run_episode

    items = []
    with Emulator(scene) as emu:
        planner = make_planner(None)
        target = scene.target
        description = next(o.description for o in scene.objects if o.name == target)
        instruction = f"Grasp the {description}."
        result = run_episode(emu, target, seed, hold_seconds=VERIFY_HOLD_S)
        cases = [("after_lift", emu.render("head"), emu.render("wrist"), emu.ground_truth()[target].in_hand)]
        if cases[0][3]:
            emu.drop_from_hand()
            for _ in range(10):
                emu.step(emu.last_action())
            cases.append(("after_drop", emu.render("head"), emu.render("wrist"), emu.ground_truth()[target].in_hand))
        for case, head, wrist, truth in cases:
            item = {"task": "verification", "scene": scene.id, "condition": condition(scene), "object": target,
                    "case": case, "expert_success": result.success, "truth": truth}
            items.append(_judged(item, lambda: planner.verify(instruction, head, wrist), "success"))
    return items


def _judged(item: dict, ask: Callable[[], Any], verdict: str) -> dict:
    """The item with the planner's yes/no answer (its `verdict` field) scored against `item["truth"]`, or the
    error it gave."""
    try:
        out = ask()
        answer = getattr(out, verdict)
        item.update(answer=answer, correct=answer == item["truth"], reasoning=out.reasoning,
                    latency_ms=out.trace.latency_ms)
    except DexgraspError as exc:
        item.update(error=str(exc), correct=False)
    return item


def aggregate(items: list[dict]) -> dict[str, dict[str, Any]]:
    """Accuracy per task and condition (and "all"), with counts and median latency."""
    keys = {"grounding": "grounding_accuracy", "proposal": "proposal_accuracy",
            "completion": "completion_accuracy", "target_completion": "target_completion_accuracy",
            "verification": "verification_accuracy"}
    out: dict[str, dict[str, Any]] = {}
    for cond in sorted({i["condition"] for i in items}) + ["all"]:
        mine = [i for i in items if cond == "all" or i["condition"] == cond]
        row: dict[str, Any] = {}
        for task, key in keys.items():
            sel = [i for i in mine if i["task"] == task]
            if sel:
                row[key] = round(sum(bool(i["correct"]) for i in sel) / len(sel), 4)
                row[f"{task}_count"] = len(sel)
                lat = [i["latency_ms"] for i in sel if "latency_ms" in i]
                if lat:
                    row[f"{task}_latency_p50_ms"] = round(float(np.median(lat)), 1)
        out[cond] = row
    if any(i["task"] == "proposal" for i in items):
        out["per_prompt"] = {}
        for prompt in sorted({i["prompt"] for i in items if "prompt" in i}):
            row = {}
            for task, key in (("proposal", "proposal_accuracy"), ("completion", "completion_accuracy")):
                sel = [i for i in items if i.get("prompt") == prompt and i["task"] == task]
                if sel:
                    row[key] = round(sum(bool(i["correct"]) for i in sel) / len(sel), 4)
                    row[f"{task}_count"] = len(sel)
            out["per_prompt"][prompt] = row
    return out


def run(scenes: list, tasks: Iterable[str], make_planner: PlannerFactory, *, prompts: list[PromptSpec] = (),
        use_background: bool = True, seed: int = 0, min_relevant: int = 1,
        progress: Callable[[str], None] = lambda s: None) -> dict[str, Any]:
    items: list[dict] = []
    start = time.perf_counter()
    for k, scene in enumerate(scenes):
        if "grounding" in tasks:
            items += eval_grounding(scene, make_planner, use_background)
        if "proposal" in tasks:
            for spec in prompts:
                if sum(spec.selects(o) for o in scene.objects) >= min_relevant:
                    items += eval_long_horizon(scene, spec, make_planner, use_background)
        if "target_completion" in tasks:
            items += eval_target_completion(scene, make_planner, use_background, seed + k)
        if "verification" in tasks:
            items += eval_verification(scene, make_planner, seed + k)
        progress(f"{k + 1}/{len(scenes)} scenes, {len(items)} items, {time.perf_counter() - start:.0f} s")
    return {"per_item": items, "aggregated": aggregate(items)}
