"""The work cell as a ``dm_env.Environment``, built on dm_control's ``Physics``.

Same ticks, action and observation as the Gymnasium face (:mod:`hit_sim.env.interface`),
with dm_env's conventions: ``reset()`` returns a FIRST time step, ``step()`` after a
LAST one starts a new episode, and the specs are ``dm_env.specs`` arrays. The
episode's MuJoCo state is wrapped in a ``dm_control.mujoco.Physics``
(:attr:`HitDmEnv.physics`): it names the state for users and dm_control tools (``physics.named.data.site_xpos["tcp"]``);
:meth:`HitDmEnv.render` draws a view offscreen as the Gymnasium face does.

A time limit ends the episode with a LAST step whose discount is 1 (the episode
could have gone on); completion, giving up and divergence end it with discount 0.

The tick's safety cost (:class:`hit_sim.config.CostConfig`) is :attr:`HitDmEnv.cost` after each
step (dm_env's time step has no field for it), the episode's in :meth:`HitDmEnv.metrics`.
:attr:`HitDmEnv.physics` is there before the first reset (it builds the first episode, which
that reset then starts), so ``dm_control.viewer.launch(environment_loader=...)`` can show it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import dm_env
import numpy as np
from dm_control.mujoco import Physics
from dm_control.mujoco import wrapper as mj_wrapper
from dm_env import specs

from hit_sim.config import Scenario
from hit_sim.env.cell import CellEnv
from hit_sim.env.gym_env import load
from hit_sim.env.interface import (
    ACTION_FIELDS,
    OBSERVATION_FIELDS,
    Field,
    action_from_dict,
    observation_to_dict,
)
from hit_sim.env.reward import CostTracker, RewardTracker
from hit_sim.errors import ConfigError


def _spec(f: Field) -> specs.Array:
    if f.discrete:
        return specs.DiscreteArray(int(f.high) + 1, dtype=np.int64, name=f.name)
    if f.binary:
        return specs.BoundedArray(f.shape, np.int8, 0, 1, name=f.name)
    if np.isinf(f.low) or np.isinf(f.high):
        return specs.Array(f.shape, np.float64, name=f.name)
    return specs.BoundedArray(f.shape, np.float64, f.low, f.high, name=f.name)


class HitDmEnv(dm_env.Environment):
    """dm_env face of the work cell.

    Args:
        scenario: a scenario file, a :class:`Scenario`, or None for the defaults (HIT).
        overrides: dotted-key overrides, as for :class:`hit_sim.env.HitEnv`.
        seed: the first episode's seed (default: the scenario's); each later episode takes the next.
    """

    def __init__(self, scenario: str | Path | Scenario | None = None, *, overrides: Any = (),
                 seed: int | None = None) -> None:
        self.scenario = load(scenario, overrides)
        self.cell = CellEnv(self.scenario)
        self._seed = self.scenario.seed if seed is None else int(seed)
        if self._seed < 0:
            raise ConfigError(f"seed must be a whole number >= 0 (got {self._seed}; expected a trial seed)")
        self._episode = 0
        self._need_reset = True
        self._physics: Physics | None = None
        self._pending: dm_env.TimeStep | None = None  # a first episode built for ``physics``, not yet started
        self.cost = 0.0  # the last tick's safety cost
        self._renderer: Any = None  # hit_sim.render.ViewRenderer, built at the first render
        self._action_spec = {f.name: _spec(f) for f in ACTION_FIELDS}
        self._observation_spec = {f.name: _spec(f) for f in OBSERVATION_FIELDS}

    @property
    def physics(self) -> Physics:
        """The episode's MuJoCo state as dm_control's ``Physics`` (the next episode's, before the first
        reset)."""
        if self._physics is None:
            self._pending = self._new_episode()
        return self._physics

    def reset(self) -> dm_env.TimeStep:
        if self._pending is not None:  # built when physics was asked for before the first reset
            first, self._pending = self._pending, None
            return first
        return self._new_episode()

    def _new_episode(self) -> dm_env.TimeStep:
        obs = self.cell.reset(seed=self._seed + self._episode)
        self._episode += 1
        w = self.cell.world
        self._physics = Physics(mj_wrapper.MjData(w.data))  # the episode's own MjModel and MjData, wrapped
        self.reward = RewardTracker(self.cell, self.scenario.reward)
        self.costs = CostTracker(self.cell, self.scenario.cost, self.scenario.safety.tool_force_limit)
        self.cost = 0.0
        self._need_reset = False
        return dm_env.restart(self._observation(obs))

    def step(self, action: Any) -> dm_env.TimeStep:
        if self._need_reset or self._pending is not None:
            return self.reset()
        result = self.cell.step(action_from_dict(action))
        reward = self.reward.step()
        self.cost, _ = self.costs.step()
        obs = self._observation(result.observation)
        if result.terminated:
            self._need_reset = True
            return dm_env.termination(reward, obs)
        if result.truncated:
            self._need_reset = True
            return dm_env.truncation(reward, obs)
        return dm_env.transition(reward, obs)

    def _observation(self, obs: Any) -> dict[str, np.ndarray]:
        return {k: np.asarray(v, dtype=self._observation_spec[k].dtype)
                for k, v in observation_to_dict(obs, self.cell).items()}

    def action_spec(self) -> dict[str, specs.Array]:
        return self._action_spec

    def observation_spec(self) -> dict[str, specs.Array]:
        return self._observation_spec

    def render(self, camera: str = "top") -> np.ndarray:
        """One view of the current state, (output.height, output.width, 3) uint8.

        Offscreen through the Gymnasium face's renderer (:class:`hit_sim.render.ViewRenderer`:
        ``MUJOCO_GL``, or EGL where it is unset), not ``physics.render``: dm_control picks its GL
        backend when it is imported, GLFW without ``MUJOCO_GL``, which needs a display."""
        import dataclasses

        from hit_sim.render import reuse_renderer

        view = dataclasses.replace(self.scenario.output, views=(camera,))
        self._renderer = reuse_renderer(self._renderer, self.physics.model.ptr, view)
        return self._renderer.render(self.physics.data.ptr)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    @property
    def termination(self) -> str | None:
        """Why the last episode ended (``hit_sim.study.metrics.TERMINATIONS``), None while it runs."""
        return self.cell.termination

    def metrics(self) -> dict[str, Any]:
        """The episode's ``metrics.json`` record so far, with its safety cost (``cost``, ``cost_contact``, ...)."""
        return {**self.cell.metrics(), **self.costs.episode()}


__all__ = ["HitDmEnv"]
