"""Reading what a VLM answered: JSON wherever it hides, booleans from the final answer, boxes by convention.

Real answers (the paper's Appendix A shows Qwen2.5-VL's) come fenced in ```json, wrapped in prose, as a list
of one object, with a key missing, or with text after the JSON; booleans come last, after a reasoning, as
"**Output:** False", "...: True." or a bare "True". A boolean is read from the final answer only, with its
negation ("not true"), never by looking for the word anywhere.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from typing import Any

import numpy as np

from dexgrasp_client.planner import PlannerAnswerError

from .coordinates import to_image_box

BOX_KEYS = ("bbox_2d", "bbox", "box", "bounding_box")
_FENCE = re.compile(r"```(?:json|JSON)?\s*(.*?)```", re.S)
_BOOL = re.compile(r"\b(true|false|yes|no)\b", re.I)
_NEGATION = re.compile(r"\b(not|isn't|is not|never|no)\s*[\"'*`]*\s*$", re.I)
_MARKUP = re.compile(r"[*#`]+")


def _candidates(text: str) -> list[str]:
    """Substrings that may be the JSON value: the whole text, fenced blocks, then each balanced {...} / [...]."""
    found = [text.strip()] + [m.group(1).strip() for m in _FENCE.finditer(text)]
    for opener, closer in (("{", "}"), ("[", "]")):
        start = text.find(opener)
        while start != -1:
            depth, in_string, escape = 0, False, False
            for i in range(start, len(text)):
                ch = text[i]
                if in_string:
                    escape = ch == "\\" and not escape
                    if ch == '"' and not escape:
                        in_string = False
                    continue
                if ch == '"':
                    in_string = True
                elif ch == opener:
                    depth += 1
                elif ch == closer:
                    depth -= 1
                    if depth == 0:
                        found.append(text[start:i + 1])
                        break
            start = text.find(opener, start + 1)
    return found


def extract_json(text: str) -> Any:
    """The first JSON value in `text` that parses (fenced, bare, or inside prose); raises when there is none."""
    for candidate in _candidates(text):
        try:
            return json.loads(candidate)
        except (json.JSONDecodeError, ValueError):
            continue
    raise PlannerAnswerError("the answer holds no JSON", text)


@dataclass(frozen=True)
class BoxAnswer:
    box: np.ndarray
    label: str
    description: str


def parse_box_answer(text: str, convention: str, width: int, height: int) -> BoxAnswer:
    """The grounding answer: `bbox_2d` (or `bbox`/`box`), `label`, `description`; a list of objects counts
    as its first object, and a bare list of four numbers as the box."""
    value = extract_json(text)
    if isinstance(value, list):
        if len(value) == 4 and all(isinstance(v, (int, float)) for v in value):
            value = {"bbox_2d": value}
        else:
            objects = [v for v in value if isinstance(v, dict)]
            if not objects:
                raise PlannerAnswerError("the answer is a list without an object", text)
            value = objects[0]
    if not isinstance(value, dict):
        raise PlannerAnswerError(f"expected a JSON object with bbox_2d, got {type(value).__name__}", text)
    key = next((k for k in BOX_KEYS if k in value), None)
    if key is None:
        raise PlannerAnswerError(f"the answer has no box; expected one of {list(BOX_KEYS)}, got keys "
                                 f"{sorted(value)}", text)
    box = to_image_box(value[key], convention, width, height, text)
    label = str(value.get("label") or "").strip()
    description = str(value.get("description") or label).strip()
    return BoxAnswer(box, label, description)


@dataclass(frozen=True)
class Judgement:
    value: bool
    reasoning: str


def parse_judgement(text: str, key: str) -> Judgement:
    """A reasoning and a boolean: from JSON `{key: bool, "reasoning": ...}` when the answer is JSON, else from the
    last True/False (or yes/no) in the text, negated when "not" stands right before it."""
    stripped = text.strip()
    if stripped.startswith(("{", "```")):
        try:
            value = extract_json(stripped)
        except PlannerAnswerError:
            value = None
        if isinstance(value, dict) and isinstance(value.get(key), bool):
            return Judgement(value[key], str(value.get("reasoning", "")).strip())
    matches = list(_BOOL.finditer(text))
    if not matches:
        raise PlannerAnswerError(f"the answer holds no True/False for {key!r}", text)
    last = matches[-1]
    # "yes"/"no" count only as the answer's final word; inside prose ("no longer visible") they are not verdicts.
    if last.group(1).lower() in ("yes", "no") and text[last.end():].strip(" .!*`\"'\n"):
        strict = [m for m in matches if m.group(1).lower() in ("true", "false")]
        if not strict:
            raise PlannerAnswerError(f"the answer holds no True/False for {key!r}", text)
        last = strict[-1]
    value = last.group(1).lower() in ("true", "yes")
    if _NEGATION.search(text[max(0, last.start() - 12):last.start()]):
        value = not value
    reasoning = text[:last.start()]
    reasoning = _MARKUP.sub("", reasoning).strip()
    reasoning = re.sub(r"(Output|Answer|Conclusion|Reasoning)\s*:?\s*$", "", reasoning, flags=re.I).strip(" :\n")
    return Judgement(value, reasoning or _MARKUP.sub("", text).strip())


def plain_sentence(text: str) -> str:
    """A proposal answer as one instruction: markup and quotes dropped, the first non-empty line."""
    for line in _MARKUP.sub("", text).splitlines():
        line = line.strip().strip("\"'").strip()
        line = re.sub(r"^(instruction|answer|output)\s*:\s*", "", line, flags=re.I)
        if line:
            return line
    raise PlannerAnswerError("the proposal is empty", text)
