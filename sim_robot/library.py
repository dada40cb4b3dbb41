"""The object library: 36 seen (training) objects and 360 unseen (evaluation) objects, like the paper's.

Everything is generated from fixed seeds, so the library is the same on every machine and needs no files.
Unseen objects are drawn from the same twelve categories as the seen ones but are rejected when they are too
close to any seen object (same category, family, colour name and pattern, and every dimension within 1.5 cm),
so "unseen" means a new size, colour, texture or shape mix, as the paper's unseen set is new to the controller.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from sim_robot.scene import (
    COLOR_NAMES,
    PALETTE,
    BagShape,
    BottleShape,
    BoxShape,
    CanShape,
    CapsuleShape,
    CupShape,
    CylinderShape,
    FruitShape,
    SceneObject,
    SphereShape,
    Texture,
    ToyPart,
    ToyShape,
)
from sim_robot.scene_errors import unknown_name

SEEN_COUNT = 36
UNSEEN_COUNT = 360
SUBSET_SIZE = 103  # the paper's object subset S for the unseen-background and unseen-lighting evaluations
_SEEN_SEED = 20250301
_UNSEEN_SEED = 20250302
_SUBSET_SEED = 20250303

# What a dexterous hand of the G0-R's size can grasp (brief and paper §5: "graspable by our dexterous hand").
GRASPABLE_WIDTH = (0.03, 0.09)  # smaller horizontal size [m]
GRASPABLE_HEIGHT = (0.03, 0.25)  # [m]
GRASPABLE_MASS = (0.02, 0.4)  # [kg]
GRASPABLE_FRICTION = (0.6, 1.2)
SIMILAR_SIZE = 0.015  # two objects closer than this in every dimension are "the same size" [m]

TEXTURE_ADJECTIVE = {"checker": "checkered", "stripes": "striped", "dots": "polka-dot", "gradient": "two-tone"}

Rng = np.random.Generator


def _u(rng: Rng, lo: float, hi: float, digits: int = 3) -> float:
    return round(float(rng.uniform(lo, hi)), digits)


def _pick(rng: Rng, options):
    return options[int(rng.integers(len(options)))]


def _rgba(rng: Rng, colour: str) -> tuple[float, float, float, float]:
    """The palette colour with a small deterministic shade shift, so two red objects are not identical."""
    base = np.asarray(PALETTE[colour][:3])
    shade = base + rng.uniform(-0.05, 0.05, 3)
    return (*(round(float(v), 3) for v in np.clip(shade, 0.0, 1.0)), 1.0)


@dataclass(frozen=True)
class Draft:
    """One object's design before it gets a name: what a category template returns."""

    shape: object
    noun: str
    attributes: tuple[str, ...]
    mass: float


# Each category template: (rng, colour name, rgba) -> Draft. Sizes in metres, masses in kilograms.
Template = Callable[[Rng, str, tuple], Draft]


def _bottle(rng, colour, rgba):
    r = _u(rng, 0.026, 0.04)
    shape = BottleShape(
        radius=r,
        height=_u(rng, 0.15, 0.25),
        neck_radius=_u(rng, 0.010, min(0.017, r - 0.008)),
        neck_height=_u(rng, 0.025, 0.05),
        shoulder_height=_u(rng, 0.015, 0.035),
        cap_color=_rgba(rng, _pick(rng, COLOR_NAMES)),
    )
    noun = _pick(rng, ("bottle", "water bottle", "soda bottle", "juice bottle"))
    return Draft(shape, noun, ("drink", "container"), _u(rng, 0.08, 0.4))


def _can(rng, colour, rgba):
    shape = CanShape(radius=_u(rng, 0.026, 0.034), height=_u(rng, 0.08, 0.15))
    noun = _pick(rng, ("can", "soda can", "energy drink can"))
    return Draft(shape, noun, ("drink", "container"), _u(rng, 0.1, 0.4))


def _box(rng, colour, rgba):
    w = _u(rng, 0.035, 0.085)
    shape = BoxShape(size=(_u(rng, w, 0.14), w, _u(rng, 0.04, min(0.2, 4 * w))))
    noun, attrs = _pick(
        rng,
        (
            ("box", ("container",)),
            ("tea box", ("food", "drink")),
            ("cookie box", ("food", "snack", "edible")),
            ("tissue box", ()),
            ("medicine box", ("container",)),
        ),
    )
    return Draft(shape, noun, attrs, _u(rng, 0.03, 0.3))


def _juice_box(rng, colour, rgba):
    shape = BoxShape(size=(_u(rng, 0.04, 0.07), _u(rng, 0.03, 0.05), _u(rng, 0.08, 0.14)))
    return Draft(shape, _pick(rng, ("juice box", "milk carton")), ("drink", "food"), _u(rng, 0.05, 0.3))


def _snack_bag(rng, colour, rgba):
    shape = BagShape(size=(_u(rng, 0.1, 0.18), _u(rng, 0.06, 0.09), _u(rng, 0.03, 0.05)), seal_fraction=0.1)
    noun = _pick(rng, ("snack bag", "chips bag", "candy bag"))
    return Draft(shape, noun, ("food", "snack", "edible"), _u(rng, 0.02, 0.12))


def _ball(rng, colour, rgba):
    shape = SphereShape(radius=_u(rng, 0.03, 0.045))
    noun = _pick(rng, ("ball", "tennis ball", "rubber ball", "toy ball"))
    return Draft(shape, noun, ("toy", "ball"), _u(rng, 0.02, 0.25))


# Fruit colours follow the fruit, so "the yellow lemon" is never purple. Per fruit: colours, radius range [m],
# height as a fraction of the radius (flatter rests better), elongation of x over y, stem length [m], stem colour.
_BROWN_STEM = (0.35, 0.25, 0.1, 1.0)
_GREEN_STEM = (0.2, 0.45, 0.1, 1.0)
_FRUITS = {
    "apple": (("red", "green", "yellow"), (0.03, 0.045), 0.9, 1.0, 0.012, _BROWN_STEM),
    "orange": (("orange",), (0.032, 0.045), 0.95, 1.0, 0.004, _GREEN_STEM),
    "mandarin": (("orange", "yellow"), (0.025, 0.035), 0.75, 1.0, 0.004, _GREEN_STEM),
    "lemon": (("yellow",), (0.024, 0.032), 0.95, 1.35, 0.004, _GREEN_STEM),
    "lime": (("green",), (0.02, 0.028), 0.95, 1.15, 0.003, _GREEN_STEM),
    "kiwi": (("brown",), (0.022, 0.028), 0.92, 1.35, 0.0, _BROWN_STEM),
    "peach": (("pink", "orange"), (0.03, 0.042), 0.9, 1.0, 0.006, _BROWN_STEM),
    "apricot": (("orange", "yellow"), (0.02, 0.028), 0.9, 1.05, 0.004, _BROWN_STEM),
    "plum": (("purple", "red"), (0.022, 0.032), 0.9, 1.1, 0.008, _BROWN_STEM),
    "tomato": (("red", "orange", "yellow"), (0.025, 0.04), 0.75, 1.0, 0.006, _GREEN_STEM),
}
FRUIT_COLOURS: tuple[str, ...] = tuple(c for c in COLOR_NAMES if any(c in spec[0] for spec in _FRUITS.values()))


def _fruit(rng, colour, rgba):
    noun = _pick(rng, [n for n, spec in _FRUITS.items() if colour in spec[0]])
    _, (r_lo, r_hi), flat, elongation, stem, stem_rgba = _FRUITS[noun]
    ry = _u(rng, r_lo, r_hi)
    rx = round(ry * float(rng.uniform(1.0, elongation)), 3)
    rz = round(ry * flat * float(rng.uniform(0.95, 1.0)), 3)
    shape = FruitShape(radii=(rx, ry, rz), stem_length=stem, stem_color=stem_rgba)
    return Draft(shape, noun, ("fruit", "food", "edible"), _u(rng, 0.03, 0.25))


def _cup(rng, colour, rgba):
    noun = _pick(rng, ("cup", "mug", "paper cup"))
    shape = CupShape(
        radius=_u(rng, 0.03, 0.045),
        height=_u(rng, 0.07, 0.12),
        wall_thickness=0.003 if noun == "paper cup" else 0.005,
        handle=noun == "mug",
    )
    return Draft(shape, noun, ("container", "kitchen"), _u(rng, 0.03, 0.3))


def _toy_parts(kind: str, s: float, rgba, rng: Rng) -> tuple[ToyPart, ...]:
    """Composite toys at scale s; part positions are from the toy's bottom centre [m]."""

    def other():
        return _rgba(rng, _pick(rng, COLOR_NAMES))

    def P(t, size, pos, axis="z", color=None):
        return ToyPart(type=t, size=tuple(round(v * s, 4) for v in size), pos=tuple(round(v * s, 4) for v in pos),
                       axis=axis, color=color)  # fmt: skip

    if kind == "duck":
        return (
            P("cylinder", (0.024, 0.004), (0, 0, 0.004), color=(0.98, 0.5, 0.05, 1.0)),
            P("ellipsoid", (0.036, 0.026, 0.021), (0, 0, 0.027)),
            P("sphere", (0.016,), (0.02, 0, 0.058)),
            P("box", (0.009, 0.006, 0.004), (0.04, 0, 0.056), color=(0.98, 0.5, 0.05, 1.0)),
        )
    if kind == "car":
        return (
            P("box", (0.045, 0.022, 0.012), (0, 0, 0.022)),
            P("box", (0.022, 0.02, 0.01), (-0.005, 0, 0.044), color=other()),
            P("cylinder", (0.012, 0.024), (0.028, 0, 0.012), axis="y", color=(0.08, 0.08, 0.08, 1.0)),
            P("cylinder", (0.012, 0.024), (-0.028, 0, 0.012), axis="y", color=(0.08, 0.08, 0.08, 1.0)),
        )
    if kind == "robot":
        return (
            P("box", (0.022, 0.018, 0.015), (0, 0, 0.015)),
            P("box", (0.024, 0.019, 0.018), (0, 0, 0.048), color=other()),
            P("box", (0.015, 0.014, 0.012), (0, 0, 0.078)),
            P("sphere", (0.006,), (0, 0, 0.095), color=other()),
        )
    if kind == "tower":
        return (
            P("cylinder", (0.03, 0.012), (0, 0, 0.012)),
            P("box", (0.022, 0.022, 0.012), (0, 0, 0.036), color=other()),
            P("cylinder", (0.018, 0.01), (0, 0, 0.058), color=other()),
            P("sphere", (0.014,), (0, 0, 0.08), color=other()),
        )
    # mushroom
    return (
        P("cylinder", (0.016, 0.02), (0, 0, 0.02), color=(0.95, 0.92, 0.85, 1.0)),
        P("ellipsoid", (0.035, 0.035, 0.018), (0, 0, 0.042)),
    )


TOY_KINDS = ("duck", "car", "robot", "tower", "mushroom")


def _toy(rng, colour, rgba):
    kind = _pick(rng, TOY_KINDS)
    scale = round(float(rng.uniform(0.9, 1.25)), 2)
    noun = {"duck": "toy duck", "car": "toy car", "robot": "toy robot", "tower": "stacking toy",
            "mushroom": "toy mushroom"}[kind]  # fmt: skip
    return Draft(ToyShape(parts=_toy_parts(kind, scale, rgba, rng)), noun, ("toy",), _u(rng, 0.03, 0.2))


def _capsule(rng, colour, rgba):
    noun, attrs = _pick(
        rng,
        (("marker", ("stationery",)), ("glue stick", ("stationery",)), ("capsule toy", ("toy",)),
         ("sausage", ("food", "edible"))),
    )  # fmt: skip
    shape = CapsuleShape(radius=_u(rng, 0.016, 0.028), length=_u(rng, 0.08, 0.16))
    return Draft(shape, noun, attrs, _u(rng, 0.02, 0.15))


def _yogurt(rng, colour, rgba):
    shape = CylinderShape(radius=_u(rng, 0.028, 0.042), height=_u(rng, 0.05, 0.1))
    return Draft(shape, _pick(rng, ("yogurt", "pudding cup")), ("food", "edible", "snack"), _u(rng, 0.05, 0.2))


def _jar(rng, colour, rgba):
    noun, attrs = _pick(
        rng, (("jar", ("container",)), ("spice jar", ("food", "container")), ("jam jar", ("food", "container")))
    )
    shape = CylinderShape(radius=_u(rng, 0.025, 0.045), height=_u(rng, 0.06, 0.15))
    return Draft(shape, noun, attrs, _u(rng, 0.1, 0.4))


@dataclass(frozen=True)
class Category:
    name: str
    template: Template
    colours: tuple[str, ...] = COLOR_NAMES
    textured: bool = True  # whether some members carry a pattern


CATEGORIES: dict[str, Category] = {
    c.name: c
    for c in (
        Category("bottle", _bottle),
        Category("can", _can),
        Category("box", _box),
        Category("juice_box", _juice_box),
        Category("snack_bag", _snack_bag),
        Category("ball", _ball),
        Category("fruit", _fruit, colours=FRUIT_COLOURS, textured=False),
        Category("cup", _cup),
        Category("toy", _toy, textured=False),
        Category("capsule", _capsule),
        Category("yogurt", _yogurt),
        Category("jar", _jar),
    )
}
_TEXTURE_CHANCE = 0.15


def _draw(rng: Rng, category: Category, colour: str) -> tuple[Draft, tuple, Texture | None]:
    rgba = _rgba(rng, colour)
    draft = category.template(rng, colour, rgba)
    texture = None
    if category.textured and rng.uniform() < _TEXTURE_CHANCE:
        second = _pick(rng, [c for c in COLOR_NAMES if c != colour])
        texture = Texture(
            pattern=_pick(rng, tuple(TEXTURE_ADJECTIVE)), color2=_rgba(rng, second), period=_u(rng, 0.015, 0.04)
        )
    return draft, rgba, texture


def _make(name: str, category: Category, colour: str, draft: Draft, rgba, texture, rng: Rng) -> SceneObject:
    pattern = f"{TEXTURE_ADJECTIVE[texture.pattern]} " if texture else ""
    return SceneObject(
        name=name,
        category=category.name,
        shape=draft.shape,
        color=rgba,
        color_name=colour,
        texture=texture,
        mass=draft.mass,
        friction=_u(rng, *GRASPABLE_FRICTION, digits=2),
        attributes=draft.attributes,
        description=f"{colour} {pattern}{draft.noun}",
    )


def graspability_issues(obj: SceneObject) -> list[str]:
    """Why `obj` falls outside what the hand can grasp (empty when it is graspable)."""
    hx, hy, hz = obj.half_extents
    checks = (
        ("smaller horizontal size", 2 * min(hx, hy), GRASPABLE_WIDTH, "m"),
        ("height", 2 * hz, GRASPABLE_HEIGHT, "m"),
        ("mass", obj.mass, GRASPABLE_MASS, "kg"),
        ("friction", obj.friction, GRASPABLE_FRICTION, ""),
    )
    return [
        f"{obj.name}: {what} {value:.3f}{unit} outside [{lo}, {hi}]"
        for what, value, (lo, hi), unit in checks
        if not lo - 1e-9 <= value <= hi + 1e-9
    ]


def too_similar(a: SceneObject, b: SceneObject) -> bool:
    """Whether b would pass for a: same category, family and description (colour, pattern, noun), and every
    dimension within SIMILAR_SIZE."""
    if (a.category, a.shape.family, a.description) != (b.category, b.shape.family, b.description):
        return False
    return bool(np.all(np.abs(np.subtract(a.half_extents, b.half_extents)) * 2 < SIMILAR_SIZE))


def _generate(
    seed: int, per_category: int, avoid: tuple[SceneObject, ...], counters: Counter, distinct_colours: bool
) -> list[SceneObject]:
    rng = np.random.default_rng(seed)
    made: list[SceneObject] = []
    for category in CATEGORIES.values():
        mine: list[SceneObject] = []
        colours = list(category.colours)
        attempts = 0
        while len(mine) < per_category:
            attempts += 1
            if attempts > 200 * per_category:
                raise RuntimeError(f"cannot draw {per_category} distinct {category.name!r} objects; widen its ranges")
            if distinct_colours:  # seen objects: a different colour each, for a varied training set
                order = rng.permutation(len(colours))
                colour = next(colours[i] for i in order if all(o.color_name != colours[i] for o in mine))
            else:
                colour = _pick(rng, colours)
            draft, rgba, texture = _draw(rng, category, colour)
            stem = f"{colour}_{draft.noun.replace(' ', '_')}"  # "red_soda_bottle": what a user would call it
            idx = counters[stem] + 1
            obj = _make(f"{stem}_{idx:02d}", category, colour, draft, rgba, texture, rng)
            if graspability_issues(obj) or any(too_similar(o, obj) for o in (*avoid, *made, *mine)):
                continue
            counters[stem] = idx
            mine.append(obj)
        made += mine
    return made


@lru_cache(maxsize=1)
def _library() -> tuple[tuple[SceneObject, ...], tuple[SceneObject, ...]]:
    counters: Counter = Counter()
    per_seen = SEEN_COUNT // len(CATEGORIES)
    per_unseen = UNSEEN_COUNT // len(CATEGORIES)
    seen = tuple(_generate(_SEEN_SEED, per_seen, (), counters, distinct_colours=True))
    unseen = tuple(_generate(_UNSEEN_SEED, per_unseen, seen, counters, distinct_colours=False))
    return seen, unseen


def seen_objects() -> tuple[SceneObject, ...]:
    """The 36 training objects."""
    return _library()[0]


def unseen_objects() -> tuple[SceneObject, ...]:
    """The 360 evaluation objects, none too similar to a seen one."""
    return _library()[1]


@lru_cache(maxsize=1)
def unseen_subset() -> tuple[SceneObject, ...]:
    """The paper's subset S: 103 unseen objects for the background and lighting evaluations."""
    pool = unseen_objects()
    idx = np.sort(np.random.default_rng(_SUBSET_SEED).choice(len(pool), SUBSET_SIZE, replace=False))
    return tuple(pool[i] for i in idx)


def all_objects() -> tuple[SceneObject, ...]:
    return seen_objects() + unseen_objects()


@lru_cache(maxsize=1)
def _by_name() -> dict[str, SceneObject]:
    return {o.name: o for o in all_objects()}


def get_object(name: str) -> SceneObject:
    try:
        return _by_name()[name]
    except KeyError:
        raise unknown_name("library object", name, sorted(_by_name())) from None


def is_seen(name: str) -> bool:
    get_object(name)
    return any(o.name == name for o in seen_objects())
