"""Test-session setup: tests are an entry point, so they choose the GL backend before MuJoCo loads."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")


def pytest_report_header(config: object) -> list[str]:
    """The versions of every package that can change a result, and the machine: the suite's first lines."""
    from hit_sim.versions import machine, result_versions

    versions = ", ".join(f"{k} {v}" for k, v in result_versions().items())
    return [f"hit_sim results depend on: {versions}", f"machine: {machine()}"]
