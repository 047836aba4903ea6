"""hit_sim: a MuJoCo testbed for hierarchical intention tracking in human-robot assembly."""

from __future__ import annotations

__version__ = "0.1.0"

__all__ = ["__version__"]
