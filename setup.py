"""Packaging beyond pyproject.toml: the wheel carries the assets and the shipped scenarios.

Their editable home is the repository's top-level ``assets/`` and ``scenarios/`` (what a source
checkout and an editable install read); a built wheel holds copies of both in ``hit_sim/_data/``,
where :data:`hit_sim.constants.DATA_ROOT` finds them.
"""

import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

ROOT = Path(__file__).resolve().parent
DATA_FOLDERS = ("assets", "scenarios")


class BuildPyWithData(build_py):
    """``build_py`` that also copies the top-level data folders into the package (not for editable
    installs, which read them in place)."""

    def run(self) -> None:
        super().run()
        if getattr(self, "editable_mode", False):
            return
        for folder in DATA_FOLDERS:
            shutil.copytree(ROOT / folder, Path(self.build_lib) / "hit_sim" / "_data" / folder, dirs_exist_ok=True)


setup(cmdclass={"build_py": BuildPyWithData})
