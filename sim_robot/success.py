"""The paper's success metric: the target is held at least 10 cm above the table for 20 s."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sim_robot.emulator import Emulator
from sim_robot.spec import ROBOT

LIFT_HEIGHT = 0.10  # [m] lowest point of the object above the table
HOLD_SECONDS = 20.0  # [s] of simulated time


@dataclass
class SuccessDetector:
    """Step-by-step detector: call `update` after every control step; `success` once held long enough."""

    target: str
    lift_height: float = LIFT_HEIGHT
    hold_seconds: float = HOLD_SECONDS
    held_since: float | None = None
    success: bool = False
    reason: str = "not lifted yet"

    def update(self, emulator: Emulator) -> bool:
        truth = emulator.ground_truth()[self.target]
        now = emulator.sim_time
        lifted = truth.bottom_height >= self.lift_height and not truth.on_table and not truth.left_table
        if lifted:
            if self.held_since is None:
                self.held_since = now
            held = now - self.held_since
            if held + 1e-9 >= self.hold_seconds:
                self.success = True
                self.reason = f"held {held:.1f} s at >= {self.lift_height:.2f} m"
            else:
                self.reason = f"lifted, held {held:.1f} s so far"
        else:
            if self.held_since is not None:
                self.reason = (f"dropped after {now - self.held_since:.1f} s "
                               f"(bottom at {truth.bottom_height:.3f} m)")
            elif truth.left_table:
                self.reason = "object left the table"
            else:
                self.reason = f"not lifted: bottom at {truth.bottom_height:.3f} m < {self.lift_height:.2f} m"
            self.held_since = None
        return self.success


def hold_test(
    emulator: Emulator,
    target: str,
    action: np.ndarray | None = None,
    *,
    seconds: float = HOLD_SECONDS,
    lift_height: float = LIFT_HEIGHT,
) -> tuple[bool, str]:
    """Keep the last action for `seconds` of simulated time (no rendering); (success, reason)."""
    a = emulator.last_action() if action is None else np.asarray(action, dtype=np.float64)
    det = SuccessDetector(target, lift_height=lift_height, hold_seconds=seconds)
    det.update(emulator)
    if det.held_since is None:
        return False, det.reason
    # Check a few times a second: enough to see a drop, cheap because ground_truth walks only the contacts.
    steps = int(round(seconds / ROBOT.control_period))
    for i in range(steps):
        emulator.step(a)
        if i % 5 == 4 or i == steps - 1:
            if det.update(emulator):
                return True, det.reason
            if det.held_since is None:
                return False, det.reason
    det.update(emulator)
    return det.success, det.reason
