"""Errors raised by the scene layer (format, library, backgrounds, lightings, splits).

One small hierarchy so a caller (a CLI, the robot service) can catch scene problems as a group and map them to
INVALID_ARGUMENT at its edge; every message names what was wrong and lists the valid choices.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable


class SceneError(ValueError):
    """A scene, scene file or scene-related name is invalid."""


class UnknownNameError(SceneError, KeyError):
    """A name (split, background, lighting, object, camera) that is not one of the known ones."""

    def __str__(self) -> str:  # KeyError would wrap the message in quotes
        return str(self.args[0]) if self.args else ""


def unknown_name(kind: str, name: str, valid: Iterable[str]) -> UnknownNameError:
    """Build the error for an unknown `kind` name, suggesting the nearest valid one."""
    valid = list(valid)
    close = difflib.get_close_matches(str(name), valid, n=1, cutoff=0.5)
    hint = f"; did you mean {close[0]!r}?" if close else ";"
    shown = valid if len(valid) <= 20 else valid[:20] + [f"... ({len(valid) - 20} more)"]
    return UnknownNameError(f"unknown {kind} {name!r}{hint} valid {kind}s: {', '.join(map(str, shown))}")
