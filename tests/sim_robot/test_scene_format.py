"""The scene file format: schema, round trips, and validation messages that say what was wrong."""

from __future__ import annotations

import json
from pathlib import Path

import jsonschema
import pytest
import yaml

from sim_robot.scene import (
    SCHEMA_PATH,
    Scene,
    SceneObject,
    load_scenes,
    parse_scenes,
    save_scenes,
    scene_json_schema,
    scenes_to_data,
)
from sim_robot.scene_errors import SceneError
from sim_robot.splits import generate

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = sorted((ROOT / "examples" / "scenes").glob("*"))


def _scene_data() -> dict:
    return json.loads((ROOT / "examples" / "scenes" / "breakfast.json").read_text())


def test_schema_file_matches_models():
    on_disk = json.loads(SCHEMA_PATH.read_text())
    assert on_disk == scene_json_schema(), "schema drifted: run `python -m sim_robot.scene --write-schema`"


def test_schema_is_valid_and_accepts_examples_and_generated_scenes():
    schema = scene_json_schema()
    jsonschema.Draft202012Validator.check_schema(schema)
    for path in EXAMPLES:
        data = json.loads(path.read_text()) if path.suffix == ".json" else yaml.safe_load(path.read_text())
        jsonschema.validate(data, schema)
    generated = scenes_to_data(generate("unseen-backgrounds", 6, seed=3) + generate("train", 3, seed=1))
    jsonschema.validate(generated, schema)
    jsonschema.validate(generated[0], schema)


def test_schema_rejects_what_the_models_reject():
    schema = scene_json_schema()
    bad = _scene_data()
    bad["objects"][0]["shape"] = {"family": "pyramid", "size": 0.1}
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(bad, schema)
    bad = _scene_data()
    bad["lighting"] = "candle"
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(bad, schema)


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.name for p in EXAMPLES])
def test_examples_load(path):
    scenes = load_scenes(path)
    assert scenes and all(s.target is None or s.target_object is not None for s in scenes)


@pytest.mark.parametrize("suffix", [".json", ".yaml", ".yml"])
def test_round_trip(tmp_path, suffix):
    scenes = generate("unseen-lightings", 4, seed=7) + load_scenes(ROOT / "examples" / "scenes" / "breakfast.json")
    path = tmp_path / f"scenes{suffix}"
    save_scenes(scenes, path)
    assert load_scenes(path) == scenes


def test_a_file_may_hold_one_scene(tmp_path):
    path = tmp_path / "one.json"
    path.write_text(json.dumps(_scene_data()))
    (scene,) = load_scenes(path)
    assert scene.id == "breakfast-01" and scene.target == "red_apple"
    save_scenes(scene, tmp_path / "again.json")
    assert load_scenes(tmp_path / "again.json") == [scene]


def test_defaults_are_filled():
    data = _scene_data()
    for key in ("background", "lighting", "cameras", "split"):
        data.pop(key)
    scene = Scene.model_validate(data)
    assert (scene.background, scene.lighting, scene.split) == ("white_table", "white", "custom")
    car = scene.object("green_toy_car")
    assert car.description == "green toy" and car.friction == 0.9


def _error(data, source="bad.json") -> str:
    with pytest.raises(SceneError) as info:
        parse_scenes(data, source)
    return str(info.value)


def test_errors_name_the_object_and_field():
    data = _scene_data()
    data["objects"][1]["mass"] = -0.3
    data["objects"][3]["shape"]["size"] = [0.15, 0.08]
    msg = _error(data)
    assert "bad.json" in msg and "breakfast-01" in msg
    assert "objects[1] ('blue_milk_bottle').mass" in msg and "-0.3" in msg
    assert "objects[3] ('yellow_cereal_bag').shape.size" in msg


def test_unknown_names_suggest_the_near_miss():
    data = _scene_data()
    data["background"] = "wood_board"
    data["objects"][2]["color_name"] = "whte"
    msg = _error(data)
    assert "did you mean 'wooden_board'" in msg and "calibration_board" in msg
    assert "objects[2] ('white_mug').color_name" in msg and "did you mean 'white'" in msg


def test_typos_in_keys_are_errors():
    data = _scene_data()
    data["objects"][0]["frction"] = 1.0
    assert "objects[0] ('red_apple').frction: Extra inputs are not permitted" in _error(data)


@pytest.mark.parametrize(
    "mutate, expected",
    [
        (lambda d: d.update(target="red_aple"), "unknown target object 'red_aple'; did you mean 'red_apple'"),
        (lambda d: d["objects"][1].update(name="red_apple"), "'red_apple' appears more than once"),
        (lambda d: d.update(cameras={"hed": {"fovy": 40}}), "unknown camera 'hed'; did you mean 'head'"),
        (lambda d: d["objects"][0].update(pose={"x": 2.0, "y": 0.0}), "off the table"),
        (lambda d: d["objects"][0]["shape"].update(radii=[0.03, 0.03, 0.05]), "rolls over"),
        (lambda d: d["objects"][0].update(name="bad/name"), "objects[0]"),
        (lambda d: d["objects"][4]["shape"]["parts"][0].update(size=[0.1]), "takes 3 size value(s)"),
        (lambda d: d["objects"][2]["shape"].update(wall_thickness=0.015), "hollow"),
    ],
)
def test_validation_messages(mutate, expected):
    data = _scene_data()
    mutate(data)
    assert expected in _error(data)


def test_duplicate_scene_ids_and_bad_entries():
    data = _scene_data()
    assert "scene ids must be unique, repeated: breakfast-01" in _error([data, data])
    assert "scene #1 must be a mapping" in _error([data, 3])


def test_unreadable_file(tmp_path):
    path = tmp_path / "broken.json"
    path.write_text("{not json")
    with pytest.raises(SceneError, match="broken.json: not valid JSON"):
        load_scenes(path)


def test_half_extents_are_body_frame_half_sizes():
    box = SceneObject.model_validate(
        {"name": "b", "category": "box", "shape": {"family": "box", "size": [0.1, 0.06, 0.2]},
         "color": [1, 0, 0, 1], "color_name": "red", "mass": 0.1}
    )  # fmt: skip
    assert box.half_extents == pytest.approx((0.05, 0.03, 0.1))
    assert box.footprint_radius == pytest.approx((0.05**2 + 0.03**2) ** 0.5)
