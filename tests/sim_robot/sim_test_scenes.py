"""Test scenes built through the real scene model (`sim_robot.scene.Scene`) and the real scene builder."""

from __future__ import annotations

from sim_robot import library
from sim_robot.scene import CylinderShape, BoxShape, Pose, Scene, SceneObject, SphereShape


def obj(name: str, shape, x: float, y: float, yaw: float = 0.0, mass: float = 0.1, friction: float = 0.9,
        color_name: str = "red", category: str = "toy") -> SceneObject:
    from sim_robot.scene import PALETTE

    return SceneObject(name=name, category=category, shape=shape, color=PALETTE[color_name], color_name=color_name,
                       mass=mass, friction=friction, pose=Pose(x=x, y=y, yaw=yaw))


def three_objects() -> Scene:
    """A can (the target), a block and a ball."""
    return Scene(id="unit", target="can", objects=[
        obj("can", CylinderShape(radius=0.03, height=0.1), 0.5, 0.0, mass=0.2, category="can"),
        obj("block", BoxShape(size=(0.05, 0.08, 0.06)), 0.45, 0.18, yaw=0.5, color_name="blue", category="box"),
        obj("ball", SphereShape(radius=0.03), 0.6, -0.15, mass=0.05, color_name="green", category="ball"),
    ])  # fmt: skip


def library_object_at(name: str, x: float, y: float, yaw: float = 0.0) -> Scene:
    """One library object alone on the table at (x, y, yaw)."""
    o = library.get_object(name).model_copy(update={"pose": Pose(x=x, y=y, yaw=yaw)})
    return Scene(id=f"test-{name}", objects=[o], target=o.name)


def first_of_family(family: str, pool=None) -> SceneObject:
    return next(o for o in (pool or library.seen_objects()) if o.shape.family == family)


def alone(o: SceneObject) -> Scene:
    """`o` alone on the table, the target."""
    return Scene(id=f"fixed-{o.name}", objects=[o], target=o.name)


# Objects the expert grasps reliably (see test_expert.py), for tests that must not depend on its failure rate.
BOX = obj("box", BoxShape(size=(0.05, 0.1, 0.08)), 0.45, -0.1, yaw=0.4, mass=0.15, category="box")
CAN = obj("can", CylinderShape(radius=0.03, height=0.1), 0.6, -0.15, mass=0.2, category="can")
