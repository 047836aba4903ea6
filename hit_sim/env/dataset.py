"""Offline datasets of the built-in systems in Minari's format (``pip install -e ".[rl]"``).

:func:`export_minari` plays a built-in system's episodes on the Dict face
(``hit_sim/Assembly-v0``) and records them with Minari's ``DataCollector``: the
observations and actions of every tick (the actions inside the action space:
:class:`hit_sim.env.DictPolicy`), the rewards, and in the step infos the tick's safety
cost and the person's true intentions (``gt_low``, ``gt_high``, indices into
:data:`hit_sim.intention.two_level.LOW_LABELS` / ``HIGH_LABELS``). A learner loads it back
with ``minari.load_dataset(dataset_id)``; ``recover_environment()`` makes the environment it
came from. Datasets go where Minari keeps them (``MINARI_DATASETS_PATH``, default
``~/.minari/datasets``).

One dataset holds one system's episodes (chosen: the usual split of offline data by the policy
that made it; export HIT and cooperation as two datasets).
"""

from __future__ import annotations

import warnings
from collections.abc import Iterable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from hit_sim.errors import ConfigError

INFO_KEYS = ("gt_low", "gt_high", "cost")  # what each step's info keeps (its shape the same every step)


class StepInfo(gym.Wrapper):
    """Keeps of ``info`` what a dataset stores each step: the true intentions and the cost (the
    running metrics and the labels are not per-step data)."""

    def _slim(self, info: dict[str, Any]) -> dict[str, Any]:
        return {"gt_low": np.int64(info["gt_low"]), "gt_high": np.int64(info["gt_high"]),
                "cost": np.float64(info["cost"])}

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        return obs, self._slim(info)

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        obs, reward, term, trunc, info = self.env.step(action)
        return obs, reward, term, trunc, self._slim(info)


def export_minari(dataset_id: str, system: str, *, seeds: Iterable[int] = range(10),
                  subjects: Sequence[str] = ("s1", "s2", "s3", "s4", "s5"), scenario: str | None = None,
                  overrides: Sequence[str] = (), author: str | None = None) -> Any:
    """Record ``system``'s episodes, one per subject and seed (the study's pairing), as the Minari
    dataset ``dataset_id`` (``"hit_sim/hit-v0"``), and return it (a ``MinariDataset``).

    Args:
        system: a built-in system (``hit``, ``cooperation``, ...), the policy the episodes show.
        scenario: a scenario file for the episodes (default: the defaults); ``overrides`` on it.

    Raises:
        ConfigError: Minari is not installed, or a bad system, subject or key (one line).
    """
    try:
        import minari
    except ImportError:
        raise ConfigError("export_minari needs Minari (expected: pip install -e \".[rl]\")") from None
    from minari.data_collector import EpisodeBuffer

    from hit_sim.registry import SUBJECTS

    for subject in subjects:  # all of them before the first episode is recorded
        if subject not in SUBJECTS:
            raise ConfigError(f"export_minari: unknown subject {subject!r} (expected s1..s5 or pop<seed>-<index>)")

    import hit_sim.env
    from hit_sim import __version__

    made = gym.make(hit_sim.env.ENV_ID, scenario=scenario, overrides=[*overrides, f"system={system}"],
                    disable_env_checker=True)
    env = StepInfo(made)
    base = env.unwrapped
    episodes = []
    for subject in subjects:
        for seed in seeds:
            options = {"subject": subject}
            obs, info = env.reset(seed=int(seed), options=options)
            policy = base.system_policy()
            observations, infos = [obs], [info]
            actions, rewards, terms, truncs = [], [], [], []
            while True:
                action = policy(obs)
                obs, reward, term, trunc, info = env.step(action)
                for buf, x in ((observations, obs), (infos, info), (actions, action), (rewards, reward),
                               (terms, term), (truncs, trunc)):
                    buf.append(x)
                if term or trunc:
                    break
            episodes.append(EpisodeBuffer(
                id=len(episodes), seed=int(seed), options=options, observations=_stack(observations),
                actions=_stack(actions), rewards=rewards, terminations=terms, truncations=truncs,
                infos=_stack(infos)))
    # (Minari's DataCollector would do the same, but its episode buffer needs jax for its tree maps.)
    with warnings.catch_warnings():  # Minari's advice to name an e-mail and an evaluation environment
        warnings.filterwarnings("ignore", message=r"`(author_email|eval_env)` is set to None", category=UserWarning)
        dataset = minari.create_dataset_from_buffers(
            dataset_id=dataset_id, buffer=episodes, env=made.spec, algorithm_name=f"hit_sim built-in system {system}",
            author=author or "hit_sim", code_permalink=f"hit_sim {__version__} (hit_sim.env.dataset.export_minari)",
            description=f"hit_sim: the {system} system's episodes, subjects {', '.join(subjects)} x "
                                       "seeds; infos: gt_low, gt_high (the person's true intentions), cost (the "
                                       "tick's safety cost)", data_format="hdf5")
    env.close()
    return dataset


def _stack(steps: list[dict[str, Any]]) -> dict[str, np.ndarray]:
    """A list of per-step mappings as one mapping of arrays stacked along time."""
    return {k: np.stack([np.asarray(s[k]) for s in steps]) for k in steps[0]}


__all__ = ["INFO_KEYS", "StepInfo", "export_minari"]
