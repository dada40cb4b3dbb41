"""The scene format: what is on the table, what to grasp, and under which background, lighting and cameras.

Scenes are data (DESIGN §5): JSON or YAML files that hold one scene or a list, validated by these pydantic
models. The JSON Schema in `sim_robot/schema/scene.schema.json` is generated from them (`scene_json_schema`,
or `python -m sim_robot.scene --write-schema`), so non-Python tools can validate scene files too.

Frames and units: metres, kilograms, radians; z up, the table top at z = 0. An object's body frame has its
origin at the centre of the object's axis-aligned bounding box; `pose` puts that centre at (x, y) on the
table, turned by `yaw` about z, resting on the table.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Annotated, Any, Literal, Sequence, Union

import yaml
from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Field,
    TypeAdapter,
    ValidationError,
    field_validator,
    model_validator,
)

from sim_robot.backgrounds import BACKGROUND_NAMES, TRAIN_BACKGROUND
from sim_robot.lighting import LIGHTING_NAMES, TRAIN_LIGHTING
from sim_robot.scene_errors import SceneError, unknown_name
from sim_robot.spec import ROBOT

# --- World layout: the one place these numbers live -----------------------------------------------------------
TABLE_X: tuple[float, float] = (-0.2, 1.0)  # table top extent [m]
TABLE_Y: tuple[float, float] = (-0.7, 0.7)
TABLE_Z = 0.0  # table top surface height [m]
WORKSPACE_X: tuple[float, float] = (0.35, 0.65)  # where object centres go, reachable by the arm [m]
WORKSPACE_Y: tuple[float, float] = (-0.25, 0.25)
# [m] How far beyond the workspace an object has gone once it was carried away: the drop zone is 0.4 m beyond it
# (objects placed there roll, some are dropped on the way); a knocked one moves from a few to 15 cm.
CARRIED_MARGIN = 0.10


def carried_off(position: Sequence[float], left_table: bool) -> bool:
    """Whether an object has left the workspace for good: off the table, or more than CARRIED_MARGIN beyond the
    workspace — where placing it leaves it, not where a push does (a knocked bottle rolls 15 cm within reach)."""
    x, y = float(position[0]), float(position[1])
    outside = max(WORKSPACE_X[0] - x, x - WORKSPACE_X[1], WORKSPACE_Y[0] - y, y - WORKSPACE_Y[1])
    return left_table or outside > CARRIED_MARGIN


# Colour names the planner's language understands (the words of "grasp the red bottle").
PALETTE: dict[str, tuple[float, float, float, float]] = {
    "red": (0.85, 0.12, 0.10, 1.0),
    "green": (0.15, 0.62, 0.22, 1.0),
    "blue": (0.12, 0.30, 0.85, 1.0),
    "yellow": (0.95, 0.85, 0.12, 1.0),
    "orange": (0.98, 0.50, 0.05, 1.0),
    "purple": (0.50, 0.20, 0.70, 1.0),
    "pink": (0.98, 0.55, 0.72, 1.0),
    "white": (0.96, 0.96, 0.96, 1.0),
    "black": (0.07, 0.07, 0.07, 1.0),
    "brown": (0.50, 0.30, 0.12, 1.0),
    "grey": (0.55, 0.55, 0.55, 1.0),
}
COLOR_NAMES: tuple[str, ...] = tuple(PALETTE)
CAMERA_NAMES: tuple[str, ...] = tuple(c.name for c in ROBOT.cameras)
FORMAT_VERSION = 1

_WORD = r"^[a-z][a-z0-9_]*$"
_NAME = r"^[A-Za-z0-9][A-Za-z0-9_.\-]*$"  # no '/': MuJoCo names are built as f"obj/{name}/..."

Rgba = tuple[
    Annotated[float, Field(ge=0, le=1)],
    Annotated[float, Field(ge=0, le=1)],
    Annotated[float, Field(ge=0, le=1)],
    Annotated[float, Field(ge=0, le=1)],
]
Length = Annotated[float, Field(gt=0, le=0.5, description="[m]")]
Vec3 = tuple[float, float, float]


class _Model(BaseModel):
    # Unknown keys are errors: a typo like "frction" must not silently fall back to a default.
    model_config = ConfigDict(extra="forbid", frozen=True)


# --- Shapes: one model per procedural family (geometry lives in sim_robot/objects.py) ----------------------------
class BoxShape(_Model):
    family: Literal["box"] = "box"
    size: tuple[Length, Length, Length] = Field(description="full length (x), width (y), height (z) [m]")


class CylinderShape(_Model):
    family: Literal["cylinder"] = "cylinder"
    radius: Length
    height: Length


class BottleShape(_Model):
    """Body cylinder, rounded shoulder and a narrow neck (with the cap) on top."""

    family: Literal["bottle"] = "bottle"
    radius: Length
    height: Length = Field(description="total height, cap included [m]")
    neck_radius: Length = 0.013
    neck_height: Length = 0.04
    shoulder_height: Length = 0.025
    cap_color: Rgba | None = Field(default=None, description="neck/cap colour; the body colour when absent")

    @model_validator(mode="after")
    def _proportions(self) -> BottleShape:
        if self.neck_radius >= self.radius:
            raise ValueError(f"neck_radius {self.neck_radius} must be smaller than radius {self.radius}")
        if self.neck_height + self.shoulder_height > 0.7 * self.height:
            raise ValueError("neck_height + shoulder_height must leave at least 30% of height for the body")
        return self


class CanShape(_Model):
    family: Literal["can"] = "can"
    radius: Length
    height: Length
    rim_color: Rgba = (0.75, 0.75, 0.78, 1.0)


class SphereShape(_Model):
    family: Literal["sphere"] = "sphere"
    radius: Length


class FruitShape(_Model):
    """An ellipsoid (semi-axes x, y, z) with a small stem on top; z must be the shortest axis so it rests."""

    family: Literal["fruit"] = "fruit"
    radii: tuple[Length, Length, Length]
    stem_length: Annotated[float, Field(ge=0, le=0.05)] = 0.012
    stem_color: Rgba = (0.35, 0.25, 0.1, 1.0)

    @field_validator("radii")
    @classmethod
    def _oblate(cls, v: tuple[float, float, float]) -> tuple[float, float, float]:
        if v[2] > min(v[0], v[1]) + 1e-9:
            raise ValueError(f"z radius {v[2]} must not exceed the x/y radii {v[:2]}: a tall ellipsoid rolls over")
        return v


class CapsuleShape(_Model):
    """A capsule lying on the table with its axis along body x."""

    family: Literal["capsule"] = "capsule"
    radius: Length
    length: Length = Field(description="end-to-end length, caps included [m]")

    @model_validator(mode="after")
    def _long(self) -> CapsuleShape:
        if self.length <= 2 * self.radius:
            raise ValueError(f"length {self.length} must exceed the diameter {2 * self.radius}")
        return self


class CupShape(_Model):
    """An open cup: a base disc inside a ring of wall boxes, optionally with a handle on +x."""

    family: Literal["cup"] = "cup"
    radius: Length = Field(description="outer radius [m]")
    height: Length
    wall_thickness: Annotated[float, Field(ge=0.002, le=0.02)] = 0.004
    base_thickness: Annotated[float, Field(ge=0.002, le=0.03)] = 0.006
    segments: Annotated[int, Field(ge=8, le=32)] = 14
    handle: bool = False

    @model_validator(mode="after")
    def _hollow(self) -> CupShape:
        if self.wall_thickness * 3 > self.radius:
            raise ValueError("wall_thickness must be under a third of radius so the cup stays hollow")
        if self.base_thickness * 2 > self.height:
            raise ValueError("base_thickness must be under half the height")
        return self


class BagShape(_Model):
    """A flat, puffy bag lying on the table: a body with thin crimped seals at both ends (along x)."""

    family: Literal["bag"] = "bag"
    size: tuple[Length, Length, Length] = Field(description="full length (x), width (y), thickness (z) [m]")
    seal_fraction: Annotated[float, Field(ge=0.0, le=0.3)] = 0.1


_PART_SIZES = {"box": 3, "sphere": 1, "cylinder": 2, "capsule": 2, "ellipsoid": 3}


class ToyPart(_Model):
    type: Literal["box", "sphere", "cylinder", "capsule", "ellipsoid"]
    size: tuple[Length, ...] = Field(
        description="MuJoCo half-size convention: box 3 half sizes, sphere [r], cylinder/capsule [r, half length], "
        "ellipsoid 3 radii [m]"
    )
    pos: Vec3 = Field(description="part centre relative to the toy's bottom centre [m]")
    axis: Literal["x", "y", "z"] = Field(default="z", description="long axis of a cylinder or capsule")
    color: Rgba | None = Field(default=None, description="part colour; the object's colour when absent")

    @model_validator(mode="after")
    def _size_count(self) -> ToyPart:
        want = _PART_SIZES[self.type]
        if len(self.size) != want:
            raise ValueError(f"a {self.type} part takes {want} size value(s), got {len(self.size)}")
        return self


class ToyShape(_Model):
    """A composite of 2 to 4 primitive parts."""

    family: Literal["toy"] = "toy"
    parts: tuple[ToyPart, ...] = Field(min_length=2, max_length=4)


Shape = Annotated[
    Union[
        BoxShape, CylinderShape, BottleShape, CanShape, SphereShape, FruitShape, CapsuleShape, CupShape, BagShape,
        ToyShape,
    ],
    Field(discriminator="family"),
]
SHAPE_FAMILIES: tuple[str, ...] = (
    "box", "cylinder", "bottle", "can", "sphere", "fruit", "capsule", "cup", "bag", "toy",
)  # fmt: skip


class Texture(_Model):
    """A two-colour pattern over the object's surface (the object's colour and `color2`)."""

    pattern: Literal["checker", "stripes", "dots", "gradient"]
    color2: Rgba
    period: Annotated[float, Field(gt=0.002, le=0.2)] = 0.02  # pattern repeat length on the surface [m]


class Pose(_Model):
    x: float = Field(description="[m], world x of the object's centre")
    y: float = Field(description="[m], world y of the object's centre")
    yaw: float = Field(default=0.0, description="[rad] about z")

    @model_validator(mode="after")
    def _on_table(self) -> Pose:
        if not (TABLE_X[0] <= self.x <= TABLE_X[1] and TABLE_Y[0] <= self.y <= TABLE_Y[1]):
            raise ValueError(f"({self.x}, {self.y}) is off the table (x in {TABLE_X}, y in {TABLE_Y})")
        return self


def _check_color_name(v: str) -> str:
    if v not in PALETTE:
        raise unknown_name("colour name", v, COLOR_NAMES)
    return v


class SceneObject(_Model):
    name: str = Field(pattern=_NAME, description="unique within the scene, e.g. red_bottle_03")
    category: str = Field(pattern=_WORD, description="bottle, can, box, snack_bag, ball, fruit, cup, toy, ...")
    shape: Shape
    color: Rgba
    color_name: Annotated[str, AfterValidator(_check_color_name), Field(json_schema_extra={"enum": list(COLOR_NAMES)})]
    texture: Texture | None = None
    mass: Annotated[float, Field(gt=0, le=5.0, description="[kg]")]
    friction: Annotated[float, Field(gt=0, le=3.0, description="sliding friction coefficient")] = 0.9
    pose: Pose = Pose(x=0.5, y=0.0)
    attributes: tuple[Annotated[str, Field(pattern=_WORD)], ...] = Field(
        default=(), description="edible, food, drink, snack, fruit, toy, container, ..."
    )
    description: str = Field(default="", description="short phrase for language, e.g. 'red soda bottle'")

    @model_validator(mode="after")
    def _default_description(self) -> SceneObject:
        if not self.description:
            object.__setattr__(self, "description", f"{self.color_name} {self.category.replace('_', ' ')}")
        return self

    @property
    def half_extents(self) -> tuple[float, float, float]:
        """Axis-aligned half sizes of the object in its body frame [m]."""
        from sim_robot.objects import half_extents  # geometry lives with the builders; imported late (cycle)

        return half_extents(self.shape)

    @property
    def footprint_radius(self) -> float:
        """Radius of the object's bounding circle on the table, whatever its yaw [m]."""
        hx, hy, _ = self.half_extents
        return math.hypot(hx, hy)


class CameraOverride(_Model):
    """Replace parts of a camera's placement; pos and lookat are in the camera's parent body frame."""

    pos: Vec3 | None = None
    lookat: Vec3 | None = None
    fovy: Annotated[float, Field(gt=1, lt=170, description="vertical field of view [deg]")] | None = None
    size: tuple[Annotated[int, Field(ge=16, le=4096)], Annotated[int, Field(ge=16, le=4096)]] | None = Field(
        default=None, description="[width, height] in pixels"
    )


def _check_background(v: str) -> str:
    if v not in BACKGROUND_NAMES:
        raise unknown_name("background", v, BACKGROUND_NAMES)
    return v


def _check_lighting(v: str) -> str:
    if v not in LIGHTING_NAMES:
        raise unknown_name("lighting", v, LIGHTING_NAMES)
    return v


class Scene(_Model):
    format_version: Literal[1] = FORMAT_VERSION
    id: str = Field(pattern=_NAME)
    split: str = Field(default="custom", pattern=r"^[a-z0-9][a-z0-9_\-]*$")
    objects: list[SceneObject]
    target: str | None = Field(default=None, description="name of the object to grasp")
    background: Annotated[
        str, AfterValidator(_check_background), Field(json_schema_extra={"enum": list(BACKGROUND_NAMES)})
    ] = TRAIN_BACKGROUND
    lighting: Annotated[
        str, AfterValidator(_check_lighting), Field(json_schema_extra={"enum": list(LIGHTING_NAMES)})
    ] = TRAIN_LIGHTING
    cameras: dict[str, CameraOverride] = Field(default_factory=dict, description=f"keys: {', '.join(CAMERA_NAMES)}")
    notes: str = ""

    @field_validator("cameras")
    @classmethod
    def _known_cameras(cls, v: dict[str, CameraOverride]) -> dict[str, CameraOverride]:
        for name in v:
            if name not in CAMERA_NAMES:
                raise unknown_name("camera", name, CAMERA_NAMES)
        return v

    @model_validator(mode="after")
    def _names(self) -> Scene:
        seen: set[str] = set()
        for obj in self.objects:
            if obj.name in seen:
                raise ValueError(f"object name {obj.name!r} appears more than once")
            seen.add(obj.name)
        if self.target is not None and self.target not in seen:
            raise unknown_name("target object", self.target, [o.name for o in self.objects])
        return self

    def object(self, name: str) -> SceneObject:
        for obj in self.objects:
            if obj.name == name:
                return obj
        raise unknown_name("object", name, [o.name for o in self.objects])

    def cleared(self) -> Scene:
        """The same table, lighting and cameras with no object on it: the workcell's set-up picture."""
        return self.model_copy(update={"objects": [], "target": None})

    @property
    def target_object(self) -> SceneObject | None:
        return None if self.target is None else self.object(self.target)


# --- Files ------------------------------------------------------------------------------------------------------
_FILE = TypeAdapter(Union[Scene, list[Scene]])


def _where(raw: Any, loc: tuple[Any, ...]) -> str:
    """Render a pydantic error location, naming objects by their name: objects[2] 'red_bottle_03'.mass."""
    parts: list[str] = []
    node = raw
    for i, key in enumerate(loc):
        if isinstance(key, int):
            label = f"[{key}]"
            node = node[key] if isinstance(node, list) and key < len(node) else None
            if isinstance(node, dict) and "name" in node and i > 0 and loc[i - 1] == "objects":
                label += f" ({node['name']!r})"
            parts.append(label)
        else:
            # Discriminated-union branch tags ("bottle") are not keys of the data; skip them in the path.
            if isinstance(node, dict) and key not in node and parts and parts[-1].endswith("shape"):
                continue
            parts.append(f".{key}" if parts else str(key))
            node = node.get(key) if isinstance(node, dict) else None
    return "".join(parts) or "(top level)"


def _format_errors(err: ValidationError, raw: Any, source: str, index: int | None) -> str:
    scene_id = raw.get("id") if isinstance(raw, dict) else None
    head = f"{source}: scene {scene_id!r}" if scene_id else f"{source}: scene #{index if index is not None else 0}"
    lines = [f"{head} is invalid ({err.error_count()} error(s)):"]
    for e in err.errors():
        msg = e["msg"].removeprefix("Value error, ")
        got = e.get("input")
        shown = f" (got {got!r})" if isinstance(got, (int, float, str)) and e["type"] != "extra_forbidden" else ""
        if isinstance(got, str) and got in msg:
            shown = ""  # the message already quotes it
        lines.append(f"  - {_where(raw, tuple(e['loc']))}: {msg}{shown}")
    return "\n".join(lines)


def parse_scenes(data: Any, source: str = "<data>") -> list[Scene]:
    """Validate already-parsed JSON/YAML data holding one scene or a list of scenes."""
    entries = data if isinstance(data, list) else [data]
    scenes: list[Scene] = []
    errors: list[str] = []
    for i, entry in enumerate(entries):
        if not isinstance(entry, dict):
            errors.append(f"{source}: scene #{i} must be a mapping, got {type(entry).__name__}")
            continue
        try:
            scenes.append(Scene.model_validate(entry))
        except ValidationError as err:
            errors.append(_format_errors(err, entry, source, i))
    ids = [s.id for s in scenes]
    dupes = sorted({i for i in ids if ids.count(i) > 1})
    if dupes:
        errors.append(f"{source}: scene ids must be unique, repeated: {', '.join(dupes)}")
    if errors:
        raise SceneError("\n".join(errors))
    return scenes


def load_scenes(path: str | Path) -> list[Scene]:
    """Read a .json, .yaml or .yml file holding one scene or a list of scenes."""
    path = Path(path)
    text = path.read_text()
    try:
        data = yaml.safe_load(text) if path.suffix.lower() in (".yaml", ".yml") else json.loads(text)
    except (json.JSONDecodeError, yaml.YAMLError) as err:
        raise SceneError(f"{path}: not valid {path.suffix.lstrip('.').upper() or 'JSON'}: {err}") from None
    return parse_scenes(data, str(path))


def scenes_to_data(scenes: list[Scene]) -> list[dict[str, Any]]:
    return [s.model_dump(mode="json", exclude_defaults=False) for s in scenes]


def save_scenes(scenes: list[Scene] | Scene, path: str | Path) -> None:
    """Write scenes as a list to .json (default) or .yaml/.yml, by the file's suffix."""
    scenes = [scenes] if isinstance(scenes, Scene) else list(scenes)
    path = Path(path)
    data = scenes_to_data(scenes)
    if path.suffix.lower() in (".yaml", ".yml"):
        path.write_text(yaml.safe_dump(data, sort_keys=False))
    else:
        path.write_text(json.dumps(data, indent=1) + "\n")


# --- Schema -----------------------------------------------------------------------------------------------------
SCHEMA_PATH = Path(__file__).with_name("schema") / "scene.schema.json"


def scene_json_schema() -> dict[str, Any]:
    """JSON Schema (2020-12) of a scene file: one scene or a list of scenes."""
    schema = _FILE.json_schema()
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "$id": "https://dexgrasp.dev/schema/scene.schema.json",
        "title": "dexgrasp scene file",
        "description": "One scene or a list of scenes. Generated from sim_robot/scene.py; do not edit by hand.",
        **schema,
    }


def write_schema(path: Path = SCHEMA_PATH) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(scene_json_schema(), indent=2, sort_keys=True) + "\n")


def main(argv: list[str] | None = None) -> int:
    """`python -m sim_robot.scene check FILE...` validates scene files; `--write-schema` regenerates the schema."""
    args = sys.argv[1:] if argv is None else argv
    if args == ["--write-schema"]:
        write_schema()
        print(f"wrote {SCHEMA_PATH}")
        return 0
    if len(args) >= 2 and args[0] == "check":
        failed = 0
        for name in args[1:]:
            try:
                scenes = load_scenes(name)
                print(f"{name}: {len(scenes)} scene(s) ok")
            except (SceneError, OSError) as err:
                failed += 1
                print(err, file=sys.stderr)
        return 1 if failed else 0
    print("usage: python -m sim_robot.scene check FILE... | --write-schema", file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main())
