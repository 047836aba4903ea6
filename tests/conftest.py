"""Test-session setup: tests are an entry point, so they choose the GL backend before MuJoCo loads."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")


def pytest_terminal_summary(terminalreporter: object) -> None:
    """The versions of every package that can change a result, and the machine, after the results (shown
    with -q too, where pytest drops its header)."""
    from hit_sim.versions import machine, result_versions

    versions = ", ".join(f"{k} {v}" for k, v in result_versions().items())
    terminalreporter.write_sep("-", "versions")  # type: ignore[attr-defined]
    terminalreporter.write_line(f"hit_sim results depend on: {versions}")  # type: ignore[attr-defined]
    terminalreporter.write_line(f"machine: {machine()}")  # type: ignore[attr-defined]
