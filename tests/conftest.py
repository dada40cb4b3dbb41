import os

# Offscreen rendering without a GPU; set before anything imports mujoco.
os.environ.setdefault("MUJOCO_GL", "egl")
