"""The robot's specification: joint names, limits, units, cameras, control rate.

This module is the single source of truth for the robot. The robot-driver service serves it through
`Describe`, the MJCF model is checked against it by the tests, and nothing else re-types these numbers.
The 13-value state/action layout is the paper's: 7 arm joint angles then 6 hand joint values.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class JointSpec:
    name: str
    lower: float  # [rad]
    upper: float  # [rad]
    max_speed: float  # [rad/s], the driver clamps commanded targets to this rate
    unit: str = "rad"
    group: str = "arm"  # "arm" or "hand"


@dataclass(frozen=True)
class CameraSpec:
    name: str
    width: int
    height: int
    fovy_deg: float  # vertical field of view [deg]
    description: str


# Arm limits follow the RealMan RM75 data sheet (±3.1, ±2.268, ±3.1, ±2.355, ±3.1, ±2.233, ±6.28 rad).
_ARM_LIMITS = (3.1, 2.268, 3.1, 2.355, 3.1, 2.233, 6.28)
_ARM_MAX_SPEED = 2.0  # [rad/s], well below the RM75's ~3.1 rad/s so that demonstrations stay smooth

# Hand joints of a PsiBot G0-R-like 6-DoF hand; each value is the proximal joint angle, distal phalanges
# follow through couplings in the model. 0 = open, upper = fully curled.
_HAND = (
    ("thumb_rotation", 0.0, 1.6),
    ("thumb_flexion", 0.0, 1.0),
    ("index", 0.0, 1.6),
    ("middle", 0.0, 1.6),
    ("ring", 0.0, 1.6),
    ("little", 0.0, 1.6),
)
_HAND_MAX_SPEED = 4.0  # [rad/s]


@dataclass(frozen=True)
class RobotSpec:
    name: str
    joints: tuple[JointSpec, ...]
    cameras: tuple[CameraSpec, ...]
    control_hz: float = 20.0
    physics_timestep: float = 0.002  # [s]
    home: tuple[float, ...] = field(default=())

    @property
    def dof(self) -> int:
        return len(self.joints)

    @property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(j.name for j in self.joints)

    @property
    def lower(self) -> np.ndarray:
        return np.array([j.lower for j in self.joints], dtype=np.float64)

    @property
    def upper(self) -> np.ndarray:
        return np.array([j.upper for j in self.joints], dtype=np.float64)

    @property
    def max_speed(self) -> np.ndarray:
        return np.array([j.max_speed for j in self.joints], dtype=np.float64)

    @property
    def control_period(self) -> float:
        return 1.0 / self.control_hz

    @property
    def arm_slice(self) -> slice:
        return slice(0, sum(1 for j in self.joints if j.group == "arm"))

    @property
    def hand_slice(self) -> slice:
        return slice(self.arm_slice.stop, self.dof)

    def camera(self, name: str) -> CameraSpec:
        for cam in self.cameras:
            if cam.name == name:
                return cam
        raise KeyError(f"unknown camera {name!r}; available: {[c.name for c in self.cameras]}")


ROBOT = RobotSpec(
    name="dexgrasp-sim-rm75-g0r",
    joints=tuple(
        JointSpec(f"arm_joint_{i + 1}", -lim, lim, _ARM_MAX_SPEED, group="arm") for i, lim in enumerate(_ARM_LIMITS)
    )
    + tuple(JointSpec(name, lo, hi, _HAND_MAX_SPEED, group="hand") for name, lo, hi in _HAND),
    # Home: arm folded towards the drop-zone side (-y), palm down, hand open, clear of the head camera's view
    # of the workspace. Thumb half rotated so that pre-shaping for a grasp is a short move.
    home=(-1.32, 0.36, -0.01, 1.93, 0.0, 0.86, 3.11, 0.8, 0.0, 0.0, 0.0, 0.0, 0.0),
    cameras=(
        CameraSpec("head", 640, 480, 42.0, "third-person view looking down at the table, like a head-mounted D435"),
        CameraSpec("wrist", 640, 480, 58.0, "close-up view on the hand, like a wrist-mounted D405"),
    ),
)

STATE_DIM = ROBOT.dof
ACTION_DIM = ROBOT.dof

# `Emulator.finger_closure` at or above this after closing: the hand closed on nothing (measured at the end of the
# expert's close phase: 0.96-0.98 with the grasp 3-4.5 cm beside a box or a can, 0.58 and 0.70 on them; policies'
# grasps that lifted their object closed up to 0.94 over a whole attempt, docs/controller.md).
CLOSED_ON_NOTHING = 0.9
