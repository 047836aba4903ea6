"""The work cell as a Gymnasium environment, ``hit_sim/Assembly-v0``.

One ``step`` is one 30 Hz tick of :class:`hit_sim.env.CellEnv`; the action and
observation are the mappings of :mod:`hit_sim.env.interface`. The robot is the
agent; the simulated human, the cameras, the trackers and the physics are the
environment. ``terminated`` when all pairs are assembled, the human gave up or
the physics diverged (``info["termination"]`` says which), ``truncated`` at the
scenario's time limit. The reward's terms and weights are the scenario's
``reward`` section (:class:`hit_sim.config.RewardConfig`).

``info`` carries the ground truth of the observed tick (``gt_low``, ``gt_high``,
indices into ``low_labels`` / ``high_labels``) and the running metrics; after
the last step, ``info["metrics"]`` is the trial's whole ``metrics.json`` record.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from hit_sim import constants as C
from hit_sim.config import Scenario
from hit_sim.env.cell import CellEnv
from hit_sim.env.interface import (
    ACTION_FIELDS,
    OBSERVATION_FIELDS,
    Field,
    action_from_dict,
    action_to_dict,
    observation_from_dict,
    observation_to_dict,
)
from hit_sim.env.reward import RewardTracker
from hit_sim.errors import ConfigError, HitSimError
from hit_sim.intention.two_level import HIGH_LABELS, LOW_LABELS
from hit_sim.systems import SystemPolicy


def _space(f: Field) -> spaces.Space:
    if f.discrete:
        return spaces.Discrete(int(f.high) + 1)
    if f.binary:
        return spaces.MultiBinary(f.shape[0])
    return spaces.Box(low=f.low, high=f.high, shape=f.shape, dtype=np.float64)


def load(scenario: str | Path | Scenario | None, overrides: Any = ()) -> Scenario:
    """A scenario from a path (with ``--set``-style overrides), a :class:`Scenario`, or the defaults."""
    from hit_sim.scenario import apply_overrides, load_scenario

    if scenario is None:
        sc = Scenario()
        return apply_overrides(sc, overrides) if overrides else sc
    if isinstance(scenario, Scenario):
        return apply_overrides(scenario, overrides) if overrides else scenario
    return load_scenario(scenario, overrides)


# What reset(options=...) may vary per episode, and the scenario key each sets.
RESET_OPTIONS = {"subject": "human.subject", "system": "system", "task_sequence": "human.task_sequence"}


def episode_scenario(scenario: Scenario, options: dict[str, Any] | None) -> Scenario:
    """``scenario`` with a reset's ``options`` applied (:data:`RESET_OPTIONS`), validated.

    Raises:
        ConfigError: an unknown option, or a value its scenario key refuses (one line).
    """
    if not options:
        return scenario
    from hit_sim.scenario import apply_overrides

    unknown = sorted(str(k) for k in options if k not in RESET_OPTIONS)
    if unknown:
        raise ConfigError(f"reset options: unknown option {unknown[0]!r} (got {sorted(map(str, options))}; "
                          f"expected some of {', '.join(RESET_OPTIONS)})")
    return apply_overrides(scenario, {RESET_OPTIONS[k]: v for k, v in options.items()}, source="reset options")


class HitEnv(gym.Env):
    """Gymnasium face of the work cell.

    Args:
        scenario: a scenario file, a :class:`Scenario`, or None for the defaults (HIT).
        overrides: dotted-key overrides (``{"human.subject": "s3"}`` or ``["time_limit=30"]``).
        render_mode: ``"rgb_array"`` for :meth:`render`, the scenario's ``output.views`` side by side
            at ``output.width`` x ``output.height`` each (offscreen; ``MUJOCO_GL`` or EGL).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(self, scenario: str | Path | Scenario | None = None, *, overrides: Any = (),
                 render_mode: str | None = None) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ConfigError(f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}")
        self.scenario = load(scenario, overrides)
        self.render_mode = render_mode
        self.action_space = spaces.Dict({f.name: _space(f) for f in ACTION_FIELDS})
        self.observation_space = spaces.Dict({f.name: _space(f) for f in OBSERVATION_FIELDS})
        self.cell = CellEnv(self.scenario)
        self._episodes = 0
        self._renderer: Any = None

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[dict[str, Any], dict[str, Any]]:
        """A new episode: the trial of the scenario with ``seed`` (the scenario's own on the first
        reset without one, then seeds drawn from the environment's generator).

        ``options`` varies this episode alone (:data:`RESET_OPTIONS`: ``subject``, ``system``,
        ``task_sequence``), validated as the scenario's keys are; an unknown option is an error."""
        super().reset(seed=seed)
        if seed is None:
            seed = self.scenario.seed if self._episodes == 0 else int(self.np_random.integers(0, 2**63 - 1))
        self.cell.scenario = episode_scenario(self.scenario, options)
        self._episodes += 1
        obs = self.cell.reset(seed=seed)
        self.reward = RewardTracker(self.cell, self.scenario.reward)
        return observation_to_dict(obs, self.cell), self._info()

    def step(self, action: Any) -> tuple[dict[str, Any], float, bool, bool, dict[str, Any]]:
        result = self.cell.step(action_from_dict(action))
        reward = self.reward.step()
        info = self._info()
        if result.terminated or result.truncated:
            info["metrics"] = self.cell.metrics()
        return (observation_to_dict(result.observation, self.cell), reward, result.terminated, result.truncated,
                info)

    def _info(self) -> dict[str, Any]:
        cell = self.cell
        human = cell.world.human
        return {"gt_low": human.gt_low, "gt_high": human.gt_high, "low_labels": LOW_LABELS,
                "high_labels": HIGH_LABELS, "termination": cell.termination, "metrics": cell.running_metrics()}

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        if self.cell.world is None:
            raise HitSimError("render() needs reset() first (there is no cell to draw yet)")
        from hit_sim.render import ViewRenderer

        if self._renderer is None or self._renderer.model is not self.cell.world.model:
            if self._renderer is not None:
                self._renderer.close()
            self._renderer = ViewRenderer(self.cell.world.model, self.scenario.output)
        return self._renderer.render(self.cell.world.data)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def system_policy(self) -> Any:
        """The scenario's own system as a policy on this environment's mappings (after ``reset``)."""
        return DictPolicy(SystemPolicy(self.cell.world.make_system(), self.cell.dt_tick))


class DictPolicy:
    """A native policy (observation -> :class:`RobotAction`) on the faces' mappings."""

    def __init__(self, policy: Any) -> None:
        self.policy = policy

    def __call__(self, obs: Any) -> dict[str, Any]:
        return action_to_dict(self.policy(observation_from_dict(obs)))


__all__ = ["DictPolicy", "HitEnv", "load"]


class HitFlatEnv(HitEnv):
    """``hit_sim/AssemblyFlat-v0``: the same episode with a flat action for learners.

    The action is ``Box(-1, 1, (4,))``: the TCP's velocity as a share of the coexistence speed
    limit in each axis (the scenario's fixed-speed share of ``control.nominal_tcp_speed``, the
    only speed the fixed-speed systems move at) and a push trigger (a push runs while the fourth
    component is above 0). The module is always coexistence: the person's guidance, the mode switch
    and the targets of the Dict face are left out (chosen: the smallest action that can assemble the
    parts; the Dict face keeps the rest). The observation, reward and ``info`` are the Dict face's.
    """

    def __init__(self, scenario: str | Path | Scenario | None = None, *, overrides: Any = (),
                 render_mode: str | None = None) -> None:
        super().__init__(scenario, overrides=overrides, render_mode=render_mode)
        self.action_space = spaces.Box(low=-1.0, high=1.0, shape=(4,), dtype=np.float64)

    def step(self, action: Any) -> tuple[dict[str, Any], float, bool, bool, dict[str, Any]]:
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if a.shape != (4,) or not np.all(np.isfinite(a)):
            raise ValueError(f"action must be 4 finite numbers in [-1, 1] (got {np.asarray(action).tolist()!r})")
        a = np.clip(a, -1.0, 1.0)
        speed = self.cell.world.coexistence_share * C.UR5E_MAX_TCP_SPEED
        native = {"use_target": 0, "target": np.zeros(3), "velocity": a[:3] * speed, "speed": np.zeros(1),
                  "push": int(a[3] > 0.0), "push_floor_z": np.zeros(1), "mode": 0, "busy": 0, "guided": 0,
                  "guided_descent": np.zeros(1)}
        return super().step(native)
