"""Test-session setup: tests are an entry point, so they choose the GL backend before MuJoCo loads."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
