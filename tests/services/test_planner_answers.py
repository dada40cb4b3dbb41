"""Reading VLM answers: the paper's real Qwen2.5-VL answers and the broken styles, prompts, coordinates."""

import numpy as np
import pytest

from dexgrasp_client.planner import PlannerAnswerError
from services.planner import prompts
from services.planner.answers import extract_json, parse_box_answer, parse_judgement, plain_sentence
from services.planner.coordinates import smart_resize, to_image_box
from services.planner.workspace import crop_to_workspace

PAPER_COMPLETION = """To determine if the user prompt has been fully completed, let's identify all the edible objects.

### Conclusion:
Since some relevant objects remain on the table, the user prompt has not been fully completed.

**Output:**
All edible objects have been removed or grasped: False."""

PAPER_BOX = """```json
{
    "bbox_2d": [357, 104, 486, 249],
    "label": "green orange snack",
    "description": "The green and orange snack bag on the right side of the table."
}
```"""


@pytest.mark.parametrize("text, expected", [
    (PAPER_COMPLETION, False),
    ("**Reasoning:** All target objects remain on the table.\n\n**Output:** False", False),
    ("The target object is no longer visible on the table and appears to be securely held.\n\nTrue", True),
    ("Reasoning: Since all the potential edible objects are no longer present...\n\nOutput: True", True),
    ("The object is not securely held, so the answer is not true.", False),
    ("It is not True that the object is held", False),  # the verdict with its negation
    ('{"reasoning": "gone from the table", "success": true}', True),
    ("The cup slipped. Answer: no", False),
])
def test_booleans_come_from_the_final_answer(text, expected):
    key = "success"
    assert parse_judgement(text, key).value is expected


def test_the_paper_code_bug_does_not_come_back():
    # `'true' in text.lower()` read this as True.
    assert parse_judgement("The grasp did not succeed; the statement 'held' is not true.", "success").value is False


def test_no_verdict_is_an_error_with_the_raw_answer():
    with pytest.raises(PlannerAnswerError) as err:
        parse_judgement("I cannot tell from these images.", "done")
    assert err.value.raw_text == "I cannot tell from these images."


def test_reasoning_drops_the_verdict():
    j = parse_judgement(PAPER_COMPLETION, "done")
    assert "some relevant objects remain" in j.reasoning and "False" not in j.reasoning[-10:]


@pytest.mark.parametrize("text", [
    PAPER_BOX,
    'Here is the box: {"bbox_2d": [357, 104, 486, 249], "label": "snack"} hope it helps',
    '[{"bbox_2d": [357, 104, 486, 249], "label": "snack", "description": "d"}]',
    '{"bbox": [357, 104, 486, 249]}\nThe snack bag is on the right.',
    "[357, 104, 486, 249]",
])
def test_boxes_are_read_from_every_style(text):
    answer = parse_box_answer(text, "pixels", 640, 480)
    np.testing.assert_allclose(answer.box, [357, 104, 486, 249])


def test_missing_box_key_names_the_keys():
    with pytest.raises(PlannerAnswerError, match="no box.*got keys \\['label'\\]"):
        parse_box_answer('{"label": "cup"}', "pixels", 640, 480)


def test_malformed_json_is_an_error():
    with pytest.raises(PlannerAnswerError, match="no JSON"):
        extract_json('{"bbox_2d": [1, 2, 3,')


def test_qwen25_boxes_are_in_the_smart_resized_frame():
    assert smart_resize(480, 640) == (476, 644)
    box = to_image_box([322, 238, 644, 476], "qwen2.5-vl", 640, 480)
    np.testing.assert_allclose(box, [320, 240, 640, 480])


def test_grid_1000_boxes_are_scaled_and_clipped():
    np.testing.assert_allclose(to_image_box([500, 500, 1100, 1000], "qwen3-vl", 640, 480), [320, 240, 640, 480])


@pytest.mark.parametrize("values, why", [
    ([10, 10, 10, 50], "empty"), ([700, 500, 900, 600], "empty"), ([50, 50, 10, 10], "top-left"),
    (["a", 1, 2, 3], "four numbers"), ([1, 2, 3], "four"), ([0, 0, float("nan"), 4], "finite"),
])
def test_degenerate_boxes_are_refused(values, why):
    with pytest.raises(PlannerAnswerError, match=why):
        to_image_box(values, "pixels", 640, 480)


def test_proposal_is_one_plain_sentence():
    assert plain_sentence('**"The green and orange snack bag on the right side of the table."**\n') == \
        "The green and orange snack bag on the right side of the table."
    with pytest.raises(PlannerAnswerError):
        plain_sentence("  \n**\n")


def test_prompts_are_the_papers_with_images_in_place():
    parts = prompts.render("propose", user_prompt="clear the table")
    text = "".join(p.text for p in parts if isinstance(p, prompts.TextPart))
    assert "complete the following user prompt: clear the table." in text
    assert "1. Prefer objects on the right, then center, then left." in text
    assert [p.name for p in parts if isinstance(p, prompts.ImagePart)] == ["initial_head_image", "current_head_image"]
    assert prompts.image_names("verify") == ("current_head_image", "current_wrist_image")
    assert '"bbox_2d": [x1, y1, x2, y2]' in prompts.GROUND
    assert "All blue objects have been removed from the table: True." in prompts.CHECK_COMPLETION
    with pytest.raises(KeyError, match="grasping_instruction"):
        prompts.render("ground")


def test_workspace_crop_paints_the_outside_white():
    image = np.zeros((100, 200, 3), np.uint8)
    out = crop_to_workspace(image, (0.25, 0.1, 0.75, 0.9))
    assert out.shape == image.shape
    assert (out[:, :50] == 255).all() and (out[:10] == 255).all() and (out[10:90, 50:150] == 0).all()
