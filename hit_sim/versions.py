"""What a result depends on besides the code: the installed packages that can change a number, and the
machine that computed it.

Every run's ``version.json``, the benchmark's report and ``tests/fingerprints.json`` record these. Two
results agree to the bit only where all of them are the same (``requirements.lock`` pins the packages;
another processor differs in about the 9th digit even with the packages pinned).
"""

from __future__ import annotations

import platform
from importlib import metadata
from pathlib import Path

__all__ = ["RESULT_PACKAGES", "machine", "result_versions"]

# The distributions whose version can change a trial's numbers: the physics (mujoco, mujoco-core), the
# compiled kernels (numba, llvmlite), the arrays and random streams (numpy), the differential IK (mink,
# its QP front end qpsolvers and solver daqp), scipy's linear algebra, dm-control's MJCF handling and
# trimesh's meshes.
RESULT_PACKAGES: tuple[str, ...] = (
    "mujoco", "mujoco-core", "numpy", "numba", "llvmlite", "scipy", "mink", "qpsolvers", "daqp",
    "dm-control", "trimesh",
)


def result_versions() -> dict[str, str | None]:
    """``{distribution: version}`` for :data:`RESULT_PACKAGES` and Python (``None``: not installed)."""
    out: dict[str, str | None] = {"python": platform.python_version()}
    for name in RESULT_PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def machine() -> str:
    """The processor and operating system, as one line: the CPU's model name, and its family and model
    numbers, where Linux gives them (one model name can cover processor generations whose vector
    units round differently: an "AMD EPYC" of family 25 and one of family 26 differ in the last bits)."""
    cpu = platform.processor() or platform.machine()
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.is_file():
        fields: dict[str, str] = {}
        for line in cpuinfo.read_text(encoding="utf-8", errors="replace").splitlines():
            key, _, value = line.partition(":")
            key = key.strip()
            if key in ("model name", "cpu family", "model") and key not in fields:
                fields[key] = value.strip()
            if not line.strip() and fields:  # the first processor's block is enough
                break
        if "model name" in fields:
            cpu = fields["model name"]
            if "cpu family" in fields and "model" in fields:
                cpu += f" (family {fields['cpu family']}, model {fields['model']})"
    return f"{cpu}, {platform.machine()}, {platform.system()}"
