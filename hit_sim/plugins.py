"""Checking a scenario's plug-ins before a trial starts.

A scenario may name its system, low-level tracker and subject by import path
(``my_lab.trackers:NearestGoalTracker``). The scenario loader only checks that
the path imports; :func:`check_plugins` checks that what it names has the
interface the trial will use, so a wrong class is one line before the trial
instead of a traceback minutes into it:

- a system is a subclass of :class:`hit_sim.systems.System` that overrides ``step``;
- a low-level tracker is a class whose instance, built as the trial builds it
  (goal centres, half sizes, ``rng=``, the ``tracking.low`` parameters), has
  ``reset()`` and ``update(position)``, and whose ``update`` returns one finite,
  non-negative probability per goal (the probe runs on its own generator, so
  the trial's random streams are untouched);
- a subject is a :class:`hit_sim.human.subjects.SubjectProfile`.

Built-in (registered) names are trusted.
"""

from __future__ import annotations

import inspect
from typing import Any

import numpy as np

from hit_sim.config import Scenario
from hit_sim.errors import PluginError

__all__ = ["check_plugins"]


def _what(obj: Any) -> str:
    return f"a {type(obj).__name__}" if not inspect.isclass(obj) else f"class {obj.__qualname__}"


def _check_system(path: str) -> None:
    from hit_sim.registry import SYSTEMS
    from hit_sim.systems import System

    cls = SYSTEMS.get(path)
    if not inspect.isclass(cls) or not issubclass(cls, System):
        raise PluginError(f"system: {path} is {_what(cls)}, not a System (expected a subclass of "
                          "hit_sim.systems.System with step(obs, dt) -> TcpCommand)")
    if cls.step is System.step:
        raise PluginError(f"system: {path} lacks step(obs, dt) (expected a subclass of hit_sim.systems.System "
                          "that overrides step)")


def _check_tracker(path: str, scenario: Scenario) -> None:
    from hit_sim.cell.scene import Layout
    from hit_sim.intention.two_level import low_tracker_params
    from hit_sim.registry import LOW_TRACKERS

    cls = LOW_TRACKERS.get(path)
    expected = ("expected a class taking (goal_centers, goal_half_sizes, *, rng, **params) with reset() "
                "and update(position) -> one probability per goal")
    if not inspect.isclass(cls):
        raise PluginError(f"tracking.low.kind: {path} is {_what(cls)}, not a class ({expected})")
    for method in ("reset", "update"):
        if not callable(getattr(cls, method, None)):
            raise PluginError(f"tracking.low.kind: {path} lacks {method}() ({expected})")
    layout = Layout.from_config(scenario.scene)
    goals = np.vstack([layout.region_centers, layout.prep_center])
    halfs = scenario.tracking.low.goal_half_size
    try:
        tracker = cls(goals, 0.05 if halfs is None else halfs, rng=np.random.default_rng(0),
                      **low_tracker_params(scenario.tracking.low))
        tracker.reset()
        p = tracker.update(goals[0] + 0.01)
    except Exception as exc:
        detail = " ".join(str(exc).split())[:200]
        raise PluginError(f"tracking.low.kind: {path} failed its probe ({type(exc).__name__}: {detail}) "
                          f"({expected})") from None
    try:
        arr = np.asarray(p, dtype=float)
    except (TypeError, ValueError):
        arr = None
    if arr is None or arr.shape != (len(goals),) or not np.all(np.isfinite(arr)) or np.any(arr < 0):
        if p is None or arr is None:
            got = "None" if p is None else type(p).__name__
        elif arr.shape != (len(goals),):
            got = f"shape {arr.shape}"
        else:
            got = "values that are not finite" if not np.all(np.isfinite(arr)) else "negative values"
        raise PluginError(f"tracking.low.kind: {path}.update returned {got} for {len(goals)} goals "
                          f"({expected}, finite and >= 0)")


def _check_subject(path: str) -> None:
    from hit_sim.human.subjects import SubjectProfile
    from hit_sim.registry import SUBJECTS

    obj = SUBJECTS.get(path)
    if not isinstance(obj, SubjectProfile):
        raise PluginError(f"human.subject: {path} is {_what(obj)}, not a SubjectProfile "
                          "(expected a hit_sim.human.subjects.SubjectProfile instance)")


def check_plugins(scenario: Scenario) -> None:
    """Check every plug-in the scenario names by import path (see the module docstring).

    Raises:
        PluginError: one line naming the key, the class and what it lacks.
    """
    if ":" in scenario.system:
        _check_system(scenario.system)
    if ":" in scenario.tracking.low.kind:
        _check_tracker(scenario.tracking.low.kind, scenario)
    if ":" in scenario.human.subject:
        _check_subject(scenario.human.subject)
