"""Scenes made of primitive free bodies (boxes, cylinders, spheres), independent of the scene library.

The emulator tests, the expert's success-rate measurement and the benchmark use these so that they exercise
exactly the contract `scene_builder.populate` promises (free bodies named ``obj/<name>`` resting on z = 0)
without depending on the procedural object families. Sizes, masses and frictions span the library's ranges.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

WORKSPACE_X = (0.35, 0.65)
WORKSPACE_Y = (-0.25, 0.25)

_COLOURS = {
    "red": (0.85, 0.15, 0.12, 1.0),
    "green": (0.15, 0.7, 0.25, 1.0),
    "blue": (0.15, 0.3, 0.85, 1.0),
    "yellow": (0.95, 0.85, 0.15, 1.0),
    "orange": (0.95, 0.5, 0.1, 1.0),
    "purple": (0.55, 0.2, 0.7, 1.0),
    "cyan": (0.1, 0.75, 0.8, 1.0),
    "brown": (0.5, 0.32, 0.18, 1.0),
}


@dataclass
class PrimitiveObject:
    name: str
    shape: str  # "box" (size = half extents), "cylinder" (radius, half height), "sphere" (radius)
    size: tuple[float, ...]
    x: float
    y: float
    yaw: float = 0.0
    mass: float = 0.1
    friction: float = 0.8
    rgba: tuple[float, float, float, float] = (0.8, 0.2, 0.2, 1.0)
    category: str = "toy"
    attributes: list[str] = field(default_factory=list)

    @property
    def half_extents(self) -> tuple[float, float, float]:
        if self.shape == "box":
            return (self.size[0], self.size[1], self.size[2])
        if self.shape == "cylinder":
            return (self.size[0], self.size[0], self.size[1])
        if self.shape == "sphere":
            return (self.size[0],) * 3
        raise ValueError(f"object {self.name!r}: unknown shape {self.shape!r}; use box, cylinder or sphere")


@dataclass
class PrimitiveScene:
    id: str
    objects: list[PrimitiveObject]
    target: str | None = None
    split: str = "test"
    background: str = "white"
    lighting: str = "white"
    cameras: dict = field(default_factory=dict)


class PrimitiveBuilder:
    """Stand-in for `sim_robot.scene_builder` with the same two functions."""

    @staticmethod
    def populate(spec: mujoco.MjSpec, scene: PrimitiveScene) -> None:
        geom_type = {"box": mujoco.mjtGeom.mjGEOM_BOX, "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER,
                     "sphere": mujoco.mjtGeom.mjGEOM_SPHERE}
        for obj in scene.objects:
            hz = obj.half_extents[2]
            body = spec.worldbody.add_body(
                name=f"obj/{obj.name}", pos=[obj.x, obj.y, hz],
                quat=[math.cos(obj.yaw / 2), 0.0, 0.0, math.sin(obj.yaw / 2)],
            )
            body.add_freejoint(name=f"obj/{obj.name}")
            size = list(obj.size) + [0.0] * (3 - len(obj.size))
            body.add_geom(name=f"obj/{obj.name}", type=geom_type[obj.shape], size=size, mass=obj.mass,
                          rgba=list(obj.rgba), friction=[obj.friction, 0.01, 0.001], condim=4)

    @staticmethod
    def animate_lighting(model: mujoco.MjModel, data: mujoco.MjData, scene: PrimitiveScene) -> None:
        return None


def random_object(rng: np.random.Generator, name: str, x: float, y: float) -> PrimitiveObject:
    """One graspable object in the library's ranges: smaller horizontal size 3-9 cm, height 3-25 cm."""
    shape = str(rng.choice(["box", "cylinder", "sphere"], p=[0.45, 0.4, 0.15]))
    colour = str(rng.choice(list(_COLOURS)))
    if shape == "box":
        small = rng.uniform(0.03, 0.09) / 2
        large = rng.uniform(small * 2, 0.12) / 2
        size: tuple[float, ...] = (small, large, rng.uniform(0.03, 0.25) / 2)
        if rng.random() < 0.5:
            size = (size[1], size[0], size[2])
    elif shape == "cylinder":
        size = (rng.uniform(0.03, 0.09) / 2, rng.uniform(0.03, 0.25) / 2)
    else:
        size = (rng.uniform(0.03, 0.08) / 2,)
    return PrimitiveObject(
        name=name, shape=shape, size=size, x=x, y=y, yaw=float(rng.uniform(-math.pi, math.pi)),
        mass=float(rng.uniform(0.02, 0.4)), friction=float(rng.uniform(0.6, 1.2)), rgba=_COLOURS[colour],
        category={"box": "box", "cylinder": "bottle", "sphere": "ball"}[shape],
    )


def random_scene(seed: int, n_objects: int = 1, *, min_gap: float = 0.02) -> PrimitiveScene:
    """Objects at random non-overlapping places in the workspace; the first one is the target."""
    rng = np.random.default_rng(seed)
    objects: list[PrimitiveObject] = []
    tries = 0
    while len(objects) < n_objects:
        tries += 1
        if tries > 2000:
            raise RuntimeError(f"seed {seed}: could not place {n_objects} objects without overlap")
        x, y = rng.uniform(*WORKSPACE_X), rng.uniform(*WORKSPACE_Y)
        obj = random_object(rng, f"object_{len(objects)}", float(x), float(y))
        r = math.hypot(obj.half_extents[0], obj.half_extents[1])
        if all(math.hypot(o.x - x, o.y - y) > r + math.hypot(o.half_extents[0], o.half_extents[1]) + min_gap
               for o in objects):
            objects.append(obj)
    return PrimitiveScene(id=f"primitive-{seed}-{n_objects}", objects=objects, target=objects[0].name)
