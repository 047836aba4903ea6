"""One trial end to end: the scenario's system as a policy on the stepped environment.

:func:`run_trial` is the loop every trial runs::

    obs = env.reset()
    while not ended:
        obs, ended = env.step(policy(obs))

with :class:`hit_sim.env.CellEnv` as the environment (scene, human, perception,
trackers, physics; its lifecycle is documented there) and the scenario's system
(:mod:`hit_sim.systems`) behind :class:`hit_sim.systems.SystemPolicy`. Every
random number derives from ``scenario.seed`` and ``scenario.human.subject``
(:func:`hit_sim.world.trial_seed_sequence`), never from the system.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np

from hit_sim.config import Scenario
from hit_sim.env.cell import CellEnv, Timer
from hit_sim.systems import System, SystemPolicy


@dataclass(frozen=True)
class TrialResult:
    """``metrics`` (JSON-serialisable, the metrics.json record, :mod:`hit_sim.study.metrics`) and ``trace``
    (trace.npz arrays, :mod:`hit_sim.study.trace`)."""

    metrics: dict[str, Any]
    trace: dict[str, np.ndarray]
    timings: dict[str, float] = field(default_factory=dict)


class Trial:
    """A trial at its first tick (the world built, the first observation sensed); ``run()`` plays it out.

    The world's parts are at hand for inspection (``world``, and as shortcuts ``model``, ``data``,
    ``human``, ``insertion``, ``perception``, ``tracker``, ``controller``, ``subject``, ``layout``);
    ``system`` is the scenario's system.
    """

    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario
        self.timer = Timer()
        self.env = CellEnv(scenario, timer=self.timer)
        self._obs = self.env.reset()
        w = self.world = self.env.world
        self.system: System = w.make_system()
        self.model: mujoco.MjModel = w.model
        self.data: mujoco.MjData = w.data
        self.human = w.human
        self.insertion = w.insertion
        self.perception = w.perception
        self.tracker = w.tracker
        self.controller = w.controller
        self.task_sequence = w.task_sequence
        self.subject = w.subject
        self.layout = w.layout

    def external_force(self, force_flange: np.ndarray) -> np.ndarray:
        """External force on the gripper [N] from an F/T reading (see :meth:`CellEnv.external_force`)."""
        return self.env.external_force(force_flange)

    def run(self, progress: Callable[[float], None] | None = None) -> TrialResult:
        """Play the trial to its end; ``progress`` gets the simulated time [s] after every tick."""
        env, obs = self.env, self._obs
        policy = SystemPolicy(self.system, env.dt_tick)
        while True:
            step = env.step(policy(obs))
            if progress is not None:
                progress(self.data.time)
            if step.terminated or step.truncated:
                break
            obs = step.observation
        trace = env.trace()
        timings = dict(self.timer.totals)
        timings["wall"] = env.wall
        return TrialResult(env.metrics(trace), trace, timings)


def run_trial(scenario: Scenario, progress: Callable[[float], None] | None = None) -> TrialResult:
    """Run one trial of ``scenario`` and return its metrics and trace."""
    return Trial(scenario).run(progress)


__all__ = ["Trial", "TrialResult", "run_trial"]
