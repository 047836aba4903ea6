"""The work cell as a Gymnasium environment, ``hit_sim/Assembly-v0``.

One ``step`` is one 30 Hz tick of :class:`hit_sim.env.CellEnv`; the action and
observation are the mappings of :mod:`hit_sim.env.interface`. The robot is the
agent; the simulated human, the cameras, the trackers and the physics are the
environment. ``terminated`` when all pairs are assembled, the human gave up or
the physics diverged (``info["termination"]`` says which), ``truncated`` at the
scenario's time limit. The reward's terms and weights are the scenario's
``reward`` section (:class:`hit_sim.config.RewardConfig`).

``info`` carries the ground truth of the observed tick (``gt_low``, ``gt_high``,
indices into ``low_labels`` / ``high_labels``), the tick's safety cost (``cost``, and its
terms in ``costs``: Safety-Gymnasium's convention; :class:`hit_sim.config.CostConfig`) and
the running metrics with the episode's cost so far; after the last step, ``info["metrics"]``
is the trial's whole ``metrics.json`` record with the episode's cost.

Per episode, ``reset(options=...)`` varies the subject, system or task order
(:data:`RESET_OPTIONS`), and a pool of subjects (``subjects``, with a train/test ``split``:
:func:`split_subjects`) is sampled from. ``action_repeat`` plays each action for that many
ticks. A running environment can be pickled or deep-copied: its state is its scenario, its
episode's seed and options and the actions played, and a copy replays them (the trial is
deterministic, so the copy is the same episode to the bit).
"""

from __future__ import annotations

import dataclasses
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from hit_sim import constants as C
from hit_sim.config import Scenario
from hit_sim.control.modules import RobotAction, TcpCommand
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
from hit_sim.env.reward import CostTracker, RewardTracker
from hit_sim.errors import ConfigError, HitSimError
from hit_sim.intention.two_level import HIGH_LABELS, LOW_LABELS
from hit_sim.registry import _shown
from hit_sim.systems import SystemPolicy


def _space(f: Field) -> spaces.Space:
    if f.discrete:
        return spaces.Discrete(int(f.high) + 1)
    if f.binary:
        return spaces.MultiBinary(f.shape[0])
    return spaces.Box(low=f.low, high=f.high, shape=f.shape, dtype=np.float64)


def load(scenario: str | Path | Scenario | None, overrides: Any = ()) -> Scenario:
    """A scenario from a path (with ``--set``-style overrides), a :class:`Scenario`, or the defaults.

    A bad override is a ConfigError that names it as the environment's ``overrides``."""
    from hit_sim.scenario import apply_overrides, load_scenario

    if scenario is None:
        sc = Scenario()
    elif isinstance(scenario, Scenario):
        sc = scenario
    else:
        sc = load_scenario(scenario)
    return apply_overrides(sc, overrides, source="overrides") if overrides else sc


# What reset(options=...) may vary per episode, and the scenario key each sets.
RESET_OPTIONS = {"subject": "human.subject", "system": "system", "task_sequence": "human.task_sequence"}
SPLITS = ("train", "test")


def split_subjects(names: Sequence[str], split: str | None) -> tuple[str, ...]:
    """The subjects of ``names`` in ``split`` (None: all of them).

    A person is a test person where :func:`hit_sim.human.population.person_split` says so (the
    recordings' test people), and a train person otherwise (the recordings' validation people
    among them): a split that a person's name alone decides, so it stays the same as a population
    grows (the built-in s1-s5: test s1 and s3).

    Raises:
        ConfigError: an unknown split, or a split with no person of ``names`` in it.
    """
    if split is None:
        return tuple(names)
    if split not in SPLITS:
        raise ConfigError(f"split must be one of {', '.join(SPLITS)} or None (got {split!r})")
    from hit_sim.human.population import SPLIT_SHARE, person_split

    test = {n for n in names if person_split(n) == "test"}
    chosen = tuple(n for n in names if (n in test) == (split == "test"))
    if not chosen:
        raise ConfigError(f"split {split!r} holds none of the subjects {list(names)} (expected a pool with a "
                          f"{split} person; the test persons are those whose name's hash is divisible by "
                          f"{SPLIT_SHARE})")
    return chosen


def subject_pool(subjects: str | Sequence[str] | None, split: str | None) -> tuple[str, ...] | None:
    """The pool a reset samples its subject from: None (the scenario's subject), ``"all"`` (the
    built-in profiles) or a sequence of subject names, then ``split``."""
    from hit_sim.human.subjects import SUBJECTS
    from hit_sim.registry import SUBJECTS as REGISTERED

    if subjects is None:
        if split is not None:
            raise ConfigError("split needs a pool of subjects (subjects='all' or a list of names)")
        return None
    names = tuple(sorted(SUBJECTS)) if subjects == "all" else subjects
    if isinstance(names, str) or not all(isinstance(n, str) for n in names) or not names:
        raise ConfigError(f"subjects must be 'all' or a non-empty list of subject names (got {subjects!r})")
    unknown = [n for n in names if n not in REGISTERED]
    if unknown:
        raise ConfigError(f"subjects: unknown subject {unknown[0]!r} (expected some of {', '.join(sorted(SUBJECTS))}, "
                          "or generated people pop<seed>-<index>: hit_sim.human.population.population_names)")
    return split_subjects(names, split)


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
        subjects: None (every episode meets the scenario's subject), ``"all"`` (the built-in
            profiles) or a list of subject names (a generated population's among them:
            :func:`hit_sim.human.population.population_names`): each reset samples one from the
            environment's generator, unless its options name one.
        split: with ``subjects``, ``"train"`` or ``"test"`` keeps that part of the pool
            (:func:`split_subjects`).
        action_repeat: ticks each action is played for (1: one 30 Hz tick a step); the reward and
            cost are the ticks' sums, and a step stops early where the episode ends.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(self, scenario: str | Path | Scenario | None = None, *, overrides: Any = (),
                 render_mode: str | None = None, subjects: str | Sequence[str] | None = None,
                 split: str | None = None, action_repeat: int = 1) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ConfigError(f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}")
        if isinstance(action_repeat, bool) or not isinstance(action_repeat, (int, np.integer)) or action_repeat < 1:
            raise ConfigError(f"action_repeat must be a whole number >= 1 (got {action_repeat!r})")
        self._init_args = {"overrides": overrides, "render_mode": render_mode, "subjects": subjects, "split": split,
                           "action_repeat": action_repeat}
        self.scenario = load(scenario, overrides)
        self.subjects = subject_pool(subjects, split)
        self.action_repeat = int(action_repeat)
        self.render_mode = render_mode
        self.action_space = spaces.Dict({f.name: _space(f) for f in ACTION_FIELDS})
        self.observation_space = spaces.Dict({f.name: _space(f) for f in OBSERVATION_FIELDS})
        self.cell = CellEnv(self.scenario)
        self._episodes = 0
        self._renderer: Any = None
        self._log: dict[str, Any] | None = None  # the running episode: its seed, options and actions
        self._warned_length = False

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[dict[str, Any], dict[str, Any]]:
        """A new episode: the trial of the scenario with ``seed`` (the scenario's own on the first
        reset without one, then seeds drawn from the environment's generator).

        ``options`` varies this episode alone (:data:`RESET_OPTIONS`: ``subject``, ``system``,
        ``task_sequence``), validated as the scenario's keys are; an unknown option is an error.
        With a pool of ``subjects``, an episode whose options name none meets one drawn from it."""
        self._check_length()
        # The environment's generator (later episodes' seeds, the pool's draws) starts from the
        # scenario's seed where the first reset names none: same scenario, same episodes.
        super().reset(seed=self.scenario.seed if seed is None and self._np_random is None else seed)
        if seed is None:
            seed = self.scenario.seed if self._episodes == 0 else int(self.np_random.integers(0, 2**63 - 1))
        options = dict(options or {})
        if self.subjects is not None and "subject" not in options:
            options["subject"] = self.subjects[int(self.np_random.integers(len(self.subjects)))]
        return self._start(seed, options)

    def _check_length(self) -> None:
        """Made by gymnasium.make (a spec on the environment), a scenario longer than the registered
        step limit is cut by make's TimeLimit before its own end and its record unless make was given
        a longer ``max_episode_steps`` (which the environment cannot see): warned once."""
        from hit_sim.env import MAX_EPISODE_STEPS

        steps = -(-self.cell.n_ticks // self.action_repeat)
        if self.spec is not None and steps > MAX_EPISODE_STEPS and not self._warned_length:
            self._warned_length = True
            warnings.warn(f"time_limit {self.scenario.time_limit:g} s is {steps} steps, more than the registered "
                          f"max_episode_steps {MAX_EPISODE_STEPS}: unless gymnasium.make got "
                          f"max_episode_steps={steps} or more, its TimeLimit ends the episode first, without the "
                          "episode's metrics record", stacklevel=3)

    def _start(self, seed: int, options: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
        self.cell.scenario = episode_scenario(self.scenario, options)
        self._episodes += 1
        obs = self._native_obs = self.cell.reset(seed=seed)
        self._log = {"seed": seed, "options": options, "actions": []}
        self.reward = RewardTracker(self.cell, self.scenario.reward)
        self.cost = CostTracker(self.cell, self.scenario.cost, self.scenario.safety.tool_force_limit)
        self._cost, self._costs = 0.0, dict.fromkeys(self.cost.totals, 0.0)
        return observation_to_dict(obs, self.cell), self._info()

    def step(self, action: Any) -> tuple[dict[str, Any], float, bool, bool, dict[str, Any]]:
        return self._step_native(action_from_dict(action), action)

    def _step_native(self, native: Any, logged: Any) -> tuple[dict[str, Any], float, bool, bool, dict[str, Any]]:
        """Play ``native`` (a :class:`RobotAction`, or a callable that makes each tick's from the
        tick's native observation) for ``action_repeat`` ticks; ``logged`` is what a copy replays
        (the step's own argument)."""
        if self._log is None:
            raise HitSimError("step() needs reset() first")
        if self.cell.termination is None:
            self._log["actions"].append(_copy_action(logged))
        reward, cost = 0.0, 0.0
        costs = dict.fromkeys(self.cost.totals, 0.0)
        tick_action = native if callable(native) else (lambda _obs: native)
        obs = self._native_obs
        for _ in range(self.action_repeat):
            result = self.cell.step(tick_action(obs))
            obs = self._native_obs = result.observation
            reward += self.reward.step()
            c, terms = self.cost.step()
            cost += c
            for k, v in terms.items():
                costs[k] += v
            if result.terminated or result.truncated:
                break
        self._cost, self._costs = cost, costs
        info = self._info()
        if result.terminated or result.truncated:
            info["metrics"] = {**self.cell.metrics(), **self.cost.episode()}
        return (observation_to_dict(result.observation, self.cell), reward, result.terminated, result.truncated,
                info)

    def _info(self) -> dict[str, Any]:
        cell = self.cell
        human = cell.world.human
        return {"gt_low": human.gt_low, "gt_high": human.gt_high, "low_labels": LOW_LABELS,
                "high_labels": HIGH_LABELS, "termination": cell.termination, "cost": self._cost,
                "costs": dict(self._costs), "metrics": {**cell.running_metrics(), **self.cost.episode()}}

    # -- copies: a running environment is its recipe and the actions it played -----------------
    def __getstate__(self) -> dict[str, Any]:
        return {"scenario": self.scenario, "init": self._init_args, "episodes": self._episodes,
                "np_random": None if self._np_random is None else self._np_random.bit_generator.state,
                "np_random_seed": self._np_random_seed,
                "log": self._log}

    def __setstate__(self, state: dict[str, Any]) -> None:
        type(self).__init__(self, state["scenario"], **{**state["init"], "overrides": ()})
        if state["np_random"] is not None:
            bit_generator = getattr(np.random, state["np_random"]["bit_generator"])()
            bit_generator.state = state["np_random"]
            self._np_random = np.random.Generator(bit_generator)
            self._np_random_seed = state["np_random_seed"]
        log = state["log"]
        if log is not None:  # the same episode, replayed to where it was
            self._start(log["seed"], log["options"])
            for a in log["actions"]:
                self.step(a)
        self._episodes = state["episodes"]

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        if self.cell.world is None:
            raise HitSimError("render() needs reset() first (there is no cell to draw yet)")
        from hit_sim.render import reuse_renderer

        self._renderer = reuse_renderer(self._renderer, self.cell.world.model, self.scenario.output)
        return self._renderer.render(self.cell.world.data)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def system_policy(self) -> Any:
        """The scenario's own system as a policy on this environment's mappings (after ``reset``)."""
        return DictPolicy(SystemPolicy(self.cell.world.make_system(), self.cell.dt_tick))


def _copy_action(action: Any) -> Any:
    """A copy of a step's action that later changes to the caller's arrays do not reach."""
    if isinstance(action, dict):
        return {k: np.array(v, copy=True) for k, v in action.items()}
    return np.array(action, copy=True)


class DictPolicy:
    """A native policy (observation -> :class:`RobotAction`) on the faces' mappings.

    Its actions lie inside the Dict face's action space: a TCP velocity command faster than the
    arm's 1 m/s (the coexistence module's attraction far from its goal) is scaled to 1 m/s along
    the same direction, which the controller's speed limit (at most 1 m/s) then brings to the same
    motion, and counted in :attr:`clipped` (ticks). The trial may then differ from
    :func:`hit_sim.trial.run_trial`'s in the last bits of such a tick's command.
    """

    def __init__(self, policy: Any) -> None:
        self.policy = policy
        self.clipped = 0

    def __call__(self, obs: Any) -> dict[str, Any]:
        action = action_to_dict(self.policy(observation_from_dict(obs)))
        v = action["velocity"]
        speed = float(np.sqrt(v @ v))
        if speed > C.UR5E_MAX_TCP_SPEED:
            action["velocity"] = v * (C.UR5E_MAX_TCP_SPEED / speed)
            self.clipped += 1
        return action


__all__ = ["RESET_OPTIONS", "DictPolicy", "HitEnv", "HitFlatEnv", "load", "split_subjects"]


RESIDUALS = (None, "hit")
RESIDUAL_OFFSET = 0.05  # [m] a full residual action moves the pose target this far (chosen: a task region's half side)


class HitFlatEnv(HitEnv):
    """``hit_sim/AssemblyFlat-v0``: the same episode with a flat action for learners.

    The action is ``Box(-1, 1, (4,))``: the TCP's velocity as a share of the coexistence speed
    limit in each axis (``control.speed_scale`` x the UR5e's 1 m/s, the only speed the fixed-speed
    systems move at) and a push trigger (a push runs while the fourth component is above 0). The
    module is always coexistence: the person's guidance, the mode switch and the targets of the
    Dict face are left out (chosen: the smallest action that can assemble the parts; the Dict face
    keeps the rest). The observation, reward, cost and ``info`` are the Dict face's.

    With ``residual="hit"`` the action corrects the HIT system instead: on each tick the system
    decides as it does alone; where it moves the TCP on its own (not pushing, not guided) the
    action's velocity is added to a velocity command and moves a pose target by up to
    ``RESIDUAL_OFFSET`` in each axis, and the action's trigger may start a push; its pushes and
    the guided ticks stand as the system gives them. The system decides every tick, also within an
    ``action_repeat``, so a zero action is the HIT system itself at any repeat
    (``info["residual_ticks"]`` counts the ticks the action acted on).
    """

    def __init__(self, scenario: str | Path | Scenario | None = None, *, overrides: Any = (),
                 render_mode: str | None = None, subjects: str | Sequence[str] | None = None,
                 split: str | None = None, action_repeat: int = 1, residual: str | None = None) -> None:
        if residual not in RESIDUALS:
            raise ConfigError(f"residual must be None or 'hit' (got {residual!r})")
        super().__init__(scenario, overrides=overrides, render_mode=render_mode, subjects=subjects, split=split,
                         action_repeat=action_repeat)
        self._init_args["residual"] = residual
        self.residual = residual
        self.action_space = spaces.Box(low=-1.0, high=1.0, shape=(4,), dtype=np.float64)

    def _start(self, seed: int, options: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
        if self.residual == "hit":
            options = {**options, "system": "hit"}
        self._base = None
        obs, info = super()._start(seed, options)
        self._base = SystemPolicy(self.cell.world.make_system(), self.cell.dt_tick) if self.residual else None
        self.residual_ticks = 0
        info["residual_ticks"] = 0
        return obs, info

    def step(self, action: Any) -> tuple[dict[str, Any], float, bool, bool, dict[str, Any]]:
        if self._log is None:
            raise HitSimError("step() needs reset() first")
        try:
            a = np.asarray(action, dtype=np.float64).reshape(-1)
        except (TypeError, ValueError):
            a = np.full(1, np.nan)
        if a.shape != (4,) or not np.all(np.isfinite(a)):
            raise ValueError(f"action must be 4 finite numbers in [-1, 1] (got {_shown(action)})")
        a = np.clip(a, -1.0, 1.0)
        speed = self.cell.world.coexistence_share * C.UR5E_MAX_TCP_SPEED
        if self._base is None:
            native: Any = RobotAction(TcpCommand(velocity=a[:3] * speed, pushing=bool(a[3] > 0.0)),
                                      C.COEXISTENCE_MODE, False)
        else:
            def native(obs: Any, a: np.ndarray = a, speed: float = speed) -> RobotAction:
                """The HIT system's decision at this tick, corrected by the action."""
                act = self._base(obs)
                cmd = act.command
                if cmd.guided or cmd.pushing:
                    return act
                if cmd.target is not None:
                    cmd = dataclasses.replace(cmd, target=np.asarray(cmd.target) + a[:3] * RESIDUAL_OFFSET)
                else:
                    cmd = dataclasses.replace(cmd, velocity=np.asarray(cmd.velocity) + a[:3] * speed)
                self.residual_ticks += 1
                return act._replace(command=dataclasses.replace(cmd, pushing=bool(a[3] > 0.0)))
        obs, reward, term, trunc, info = self._step_native(native, a)
        info["residual_ticks"] = self.residual_ticks
        return obs, reward, term, trunc, info
