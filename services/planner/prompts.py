"""The planner's four prompt texts, transcribed from the paper's Appendix A (the `tcolorbox` blocks), versioned.

This is the only place the texts live. Placeholders in angle brackets are filled by `render`: text ones
(`<user_prompt>`, `<grasping_instruction>`) with the string, image ones (`<current_head_image>` ...) by the
image itself at that point of the message, so a VLM sees each image where the paper's prompt names it.
LaTeX markup is dropped (`\\textbf{best object to grasp next}` → plain words); line breaks are kept.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Literal

PROMPT_VERSION = "dexgraspvla-appendix-a/1"

SubTask = Literal["propose", "ground", "verify", "check_completion"]
SUB_TASKS: tuple[SubTask, ...] = ("propose", "ground", "verify", "check_completion")

IMAGE_PLACEHOLDERS = ("initial_head_image", "current_head_image", "current_wrist_image")
TEXT_PLACEHOLDERS = ("user_prompt", "grasping_instruction")

PROPOSE = """You are controlling a robotic arm that needs to complete the following user prompt: <user_prompt>.

I will show you two images.
The initial image (before any actions) is: <initial_head_image>.
The current image (after the latest action) is: <current_head_image>.

Your task is to select the best object to grasp next from the current image.

To identify objects, use common sense and everyday knowledge to infer what each item is.

For example, recognize cups, bottles, fruits, snacks, boxes, tools, etc.


When choosing the best object to grasp, follow these principles:

1. Prefer objects on the right, then center, then left.

2. Avoid objects that are blocked or surrounded.

3. Avoid grasping objects that would cause other items to topple.

4. Select objects that best match the user prompt.


Please output ONLY ONE object that the robot should grasp next.


Return format (in English, natural language):

A short sentence precisely describing the target object, including:

- color.

- shape.

- relative position (e.g., "on the right", "in front", "next to the red box").


Example:

Grasp the blue cube on the right side of the table."""

GROUND = """You are a robotic vision assistant. Your task is to locate the object described below in the given image: <current_head_image> and return its bounding box.


Grasping instruction: <grasping_instruction>.


Instructions:

1. Carefully read the grasping instruction and match the target object to the best-fitting visible object in the image.

2. Select EXACTLY ONE object that best matches the description.

3. For the selected object, return the following in strict JSON format:

- "bbox_2d": [x1, y1, x2, y2] (integer pixel coordinates, top-left to bottom-right)

- "label": a short 2-4 word name, (e.g. "blue cup")

- "description": a complete, natural-language description of the object's appearance and position


Requirements:

- Only return one object.

- Coordinates must be valid and within image boundaries.

- Do not guess if the object is not visible."""

VERIFY = """I will show you two images.
The top-down view from the head camera is: <current_head_image>.
The close-up view from the wrist camera is: <current_wrist_image>.


Grasping instruction: <grasping_instruction>.


Task:

Determine whether the robotic arm has successfully grasped the target object.


You should consider:

- Whether the target object is still visible on the table.

- Whether the object is securely held in the robotic hand.


Output format:

A reasoning and a boolean value (True=successfully grasped, False=not grasped).


Keep it short and simple."""

CHECK_COMPLETION = """The robot is trying to complete the following user prompt: <user_prompt>.

I will show you two images.
The initial image (before any actions) is: <initial_head_image>.
The current image (after the latest action) is: <current_head_image>.

Please compare the two images and determine whether the user prompt has been fully completed.


Instructions:

- Only consider visible 3D objects.

- If all target objects have been removed or grasped, return True.

- If some relevant objects remain, return False.


Output format:

A reasoning and a boolean value (True=completed, False=not completed).


Example:

All blue objects have been removed from the table: True."""

TEMPLATES: dict[SubTask, str] = {
    "propose": PROPOSE, "ground": GROUND, "verify": VERIFY, "check_completion": CHECK_COMPLETION,
}  # fmt: skip

_PLACEHOLDER = re.compile(r"<([a-z_]+)>")


@dataclass(frozen=True)
class TextPart:
    text: str


@dataclass(frozen=True)
class ImagePart:
    name: str  # one of IMAGE_PLACEHOLDERS


Part = TextPart | ImagePart


def render(task: SubTask, **texts: str) -> list[Part]:
    """The prompt of `task` as text and image parts in order, text placeholders filled from `texts`."""
    if task not in TEMPLATES:
        raise KeyError(f"unknown planner sub-task {task!r}; valid: {list(SUB_TASKS)}")
    parts: list[Part] = []
    pos = 0
    template = TEMPLATES[task]
    for match in _PLACEHOLDER.finditer(template):
        name = match.group(1)
        text = template[pos:match.start()]
        if name in IMAGE_PLACEHOLDERS:
            parts.append(TextPart(text))
            parts.append(ImagePart(name))
            pos = match.end()
        elif name in TEXT_PLACEHOLDERS:
            if name not in texts:
                raise KeyError(f"prompt {task!r} needs text {name!r}")
            parts.append(TextPart(text + texts[name]))
            pos = match.end()
    parts.append(TextPart(template[pos:]))
    merged: list[Part] = []
    for part in parts:  # adjacent text parts become one, so a message has as few parts as possible
        if isinstance(part, TextPart) and merged and isinstance(merged[-1], TextPart):
            merged[-1] = TextPart(merged[-1].text + part.text)
        elif not (isinstance(part, TextPart) and not part.text):
            merged.append(part)
    return merged


def image_names(task: SubTask) -> tuple[str, ...]:
    """The images `task`'s prompt shows, in order."""
    return tuple(p.name for p in render(task, user_prompt="", grasping_instruction="") if isinstance(p, ImagePart))
