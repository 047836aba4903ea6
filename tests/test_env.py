"""The stepped environment and its Gymnasium and dm_env faces."""

from __future__ import annotations

import os
import subprocess
import sys
import unittest
import warnings

import gymnasium
import numpy as np
import pytest
from dm_env import StepType, test_utils

import hit_sim.env
from hit_sim.config import Scenario
from hit_sim.env import HitEnv
from hit_sim.env.dm import HitDmEnv
from hit_sim.errors import ConfigError
from hit_sim.scenario import load_scenario
from hit_sim.trial import run_trial


def _same(a: dict, b: dict) -> bool:
    """The same keys and arrays, to the bit (NaN where NaN: the tracked separation of a system
    without monitoring)."""
    def equal(x: np.ndarray, y: np.ndarray) -> bool:
        nan_ok = x.dtype.kind == "f" and y.dtype.kind == "f"
        return np.array_equal(x, y, equal_nan=nan_ok)
    return a.keys() == b.keys() and all(equal(np.asarray(a[k]), np.asarray(b[k])) for k in a)


def test_registered_and_made_from_a_scenario_file() -> None:
    env = gymnasium.make(hit_sim.env.ENV_ID, scenario="scenarios/cooperation.yaml", overrides=["time_limit=1"])
    obs, info = env.reset(seed=3)
    assert env.observation_space.contains(obs)
    assert env.unwrapped.cell.scenario.system == "cooperation" and env.unwrapped.cell.scenario.seed == 3
    assert info["low_labels"][info["gt_low"]] == "prep_area"  # the human starts at rest


def test_gymnasium_env_checker_passes() -> None:
    from gymnasium.utils.env_checker import check_env

    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*infinity.*")  # forces and velocities have no bound
        warnings.filterwarnings("ignore", message=".*spec.*")
        check_env(HitEnv(overrides=["time_limit=2"], render_mode="rgb_array"), skip_render_check=False)


def test_same_seed_same_actions_same_episode() -> None:
    env = HitEnv(overrides=["time_limit=4"])
    env.action_space.seed(7)
    actions = [env.action_space.sample() for _ in range(100)]
    episodes = []
    for _ in range(2):
        obs, _ = env.reset(seed=11)
        frames = [obs]
        for a in actions:
            obs, r, term, trunc, info = env.step(a)
            frames.append({**obs, "reward": r})
            if term or trunc:
                break
        episodes.append(frames)
    assert len(episodes[0]) == len(episodes[1]) > 50
    assert all(_same(a, b) for a, b in zip(*episodes, strict=True))
    # ... and another seed is another episode.
    obs, _ = env.reset(seed=12)
    for a in actions[:30]:
        obs, *_ = env.step(a)
    assert not _same(obs, episodes[0][30])


def test_a_random_policy_plays_an_episode_to_its_end() -> None:
    env = HitEnv(overrides=["time_limit=8"])
    env.action_space.seed(0)
    obs, _ = env.reset(seed=0)
    steps = 0
    while True:
        obs, reward, term, trunc, info = env.step(env.action_space.sample())
        steps += 1
        assert env.observation_space.contains(obs) and np.isfinite(reward)
        if term or trunc:
            break
    assert trunc and not term and steps == 240 and info["termination"] == "time_limit"
    assert info["metrics"]["ticks"] == 240
    with pytest.raises(Exception, match="reset"):
        env.step(env.action_space.sample())


@pytest.mark.slow
@pytest.mark.parametrize("system", ["hit", "cooperation"])
def test_the_system_as_a_policy_on_the_gym_face_is_run_trial(system: str) -> None:
    """The built-in system through the mappings gives run_trial's trial, metrics and trace, to the bit."""
    sc = load_scenario(f"scenarios/{system}.yaml", ["time_limit=25", "seed=2", "human.subject=s3"])
    env = HitEnv(sc)
    obs, _ = env.reset()
    policy = env.system_policy()
    while True:
        obs, _, term, trunc, info = env.step(policy(obs))
        if term or trunc:
            break
    ref = run_trial(sc)
    assert policy.clipped == 0  # (no command faster than 1 m/s in this trial: nothing was scaled)
    mine = {k: v for k, v in info["metrics"].items() if not k.startswith("cost")}
    assert mine == ref.metrics
    assert _same(env.cell.trace(), ref.trace)


@pytest.mark.slow
def test_reward_terms_add_up_to_the_metrics() -> None:
    sc = load_scenario("scenarios/cooperation.yaml", ["time_limit=40", "seed=0"])
    totals = {}
    for term in ("assembled", "human_force", "human_energy", "time"):
        weights = {k: 0.0 for k in ("assembled", "time", "failure", "human_force", "human_energy",
                                    "unintended_contact", "separation")}
        weights[term] = 1.0
        env = HitEnv(sc, overrides={f"reward.{k}": v for k, v in weights.items()})
        obs, _ = env.reset()
        policy = env.system_policy()
        total = 0.0
        while True:
            obs, r, term_, trunc, info = env.step(policy(obs))
            total += r
            if term_ or trunc:
                break
        totals[term] = total
        metrics = info["metrics"]
    assert totals["assembled"] == 4 - metrics["failures"] > 0
    assert -totals["human_force"] == pytest.approx(metrics["human_force"] * metrics["sim_time"], rel=1e-9)
    assert -totals["human_energy"] == pytest.approx(metrics["human_energy"], rel=1e-9)
    # The time is charged while a pair is left: to the episode's end, which is the last latch where it completed.
    assert -totals["time"] == pytest.approx(metrics["sim_time"], abs=1e-9)


def test_render_shows_both_views() -> None:
    env = HitEnv(overrides=["time_limit=1"], render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    out = env.scenario.output
    assert frame.shape == (out.height, out.width * len(out.views), 3) and frame.dtype == np.uint8
    assert frame[:, : out.width].std() > 10 and frame[:, out.width:].std() > 10
    assert not np.array_equal(frame[:, : out.width], frame[:, out.width:])
    env.close()
    assert HitEnv(overrides=["time_limit=1"]).render() is None


class DmEnvContract(test_utils.EnvironmentTestMixin, unittest.TestCase):
    """dm_env's own interface tests, with episodes long enough to end."""

    def make_object_under_test(self) -> HitDmEnv:
        return HitDmEnv(Scenario(time_limit=0.4))

    def make_action_sequence(self):  # noqa: ANN201 - dm_env's signature
        for _ in range(30):  # 12 ticks an episode: two and a half episodes
            yield self.make_action()


def test_dm_env_episode_ends_by_truncation_with_discount_one_and_renders() -> None:
    env = HitDmEnv(Scenario(time_limit=0.5), seed=4)
    ts = env.reset()
    assert ts.step_type == StepType.FIRST and env.physics.named.data.qpos.shape[0] == env.physics.model.nq
    action = {k: s.generate_value() for k, s in env.action_spec().items()}
    n = 0
    while not ts.last():
        ts = env.step(action)
        n += 1
    assert n == 15 and ts.discount == 1.0 and env.termination == "time_limit"
    assert env.metrics()["ticks"] == 15
    frame = env.render("side")
    assert frame.shape == (env.scenario.output.height, env.scenario.output.width, 3) and frame.std() > 10
    assert env.step(action).step_type == StepType.FIRST  # the next episode
    assert env.cell.scenario.seed == 5


def test_dm_env_renders_without_mujoco_gl_and_leaves_the_process_sound() -> None:
    """With MUJOCO_GL unset on a machine without a display, dm_control would render through GLFW and
    fail (and a failed context could later abort the process): the dm face draws through the offscreen
    renderer, as the Gymnasium face does, and a Gymnasium check in the same process still runs."""
    code = (
        "import gymnasium, hit_sim.env\n"
        "from gymnasium.utils.env_checker import check_env\n"
        "from hit_sim.env.dm import HitDmEnv\n"
        "env = HitDmEnv(overrides=['time_limit=1']); env.reset()\n"
        "top, side = env.render(), env.render('side')\n"
        "assert top.shape == side.shape == (360, 480, 3) and top.std() > 10 and not (top == side).all()\n"
        "env.close()\n"
        "check_env(gymnasium.make('hit_sim/AssemblyFlat-v0', scenario='hit', overrides=['time_limit=1']).unwrapped)\n"
        "print('ok')\n"
    )
    environ = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "DISPLAY", "PYOPENGL_PLATFORM")}
    done = subprocess.run([sys.executable, "-c", code], env=environ, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0 and done.stdout.strip() == "ok", done.stderr[-2000:]


def test_an_unknown_render_mode_is_a_config_error() -> None:
    with pytest.raises(ConfigError, match=r"^render_mode must be one of \['rgb_array'\] or None, got 'human'$"):
        HitEnv(render_mode="human")


def test_misuse_of_the_faces_is_a_clear_error() -> None:
    """A flag outside {0, 1} (push=-1 ran a push), render() before reset() (an AttributeError), a
    negative seed on either face (it failed late inside numpy): each a clear one-line error."""
    from hit_sim.errors import HitSimError

    env = HitEnv(render_mode="rgb_array", overrides={"time_limit": 1.0})
    with pytest.raises(HitSimError, match=r"^render\(\) needs reset\(\) first"):
        env.render()
    env.reset(seed=0)
    action = env.action_space.sample()
    for name in ("push", "use_target", "guided", "busy"):
        bad = {**action, name: np.int64(-1)}
        with pytest.raises(ValueError, match=rf"^action {name} must be 0 or 1, got -1$"):
            env.step(bad)
    with pytest.raises(ConfigError, match=r"^seed must be a whole number in \[0, 2\*\*63\) \(got -1;"):
        env.cell.reset(seed=-1)
    env.close()
    with pytest.raises(ConfigError, match=r"^seed must be a whole number >= 0 \(got -1;"):
        HitDmEnv(seed=-1)


def test_reset_options_vary_one_episode_and_are_validated() -> None:
    """``reset(options=...)`` sets this episode's subject, system and task order (it was silently
    ignored); the next reset without options is the environment's scenario again; an unknown
    option or a bad value is a one-line error."""
    env = HitEnv(overrides={"time_limit": 1.0})
    env.reset(seed=3, options={"subject": "s3", "system": "coexistence", "task_sequence": [4, 3, 2, 1]})
    sc = env.cell.scenario
    assert (sc.human.subject, sc.system, sc.human.task_sequence, sc.seed) == ("s3", "coexistence", (4, 3, 2, 1), 3)
    assert env.cell.world.task_sequence == (4, 3, 2, 1)
    env.reset(seed=3)
    sc = env.cell.scenario
    assert (sc.human.subject, sc.system, sc.human.task_sequence) == ("s1", "hit", None)
    with pytest.raises(ConfigError, match=r"^reset options: unknown option 'subjekt' \(got \['subjekt'\]; "
                                          r"expected some of subject, system, task_sequence\)$"):
        env.reset(options={"subjekt": "s3"})
    with pytest.raises(ConfigError, match=r"^reset options: human.task_sequence: not a permutation"):
        env.reset(options={"task_sequence": [1, 1, 2, 3]})


def test_the_flat_face_is_a_box_a_learner_can_take() -> None:
    """``hit_sim/AssemblyFlat-v0``: a Box(-1, 1, (4,)) action (TCP velocity as a share of the
    coexistence speed, and a push trigger) passes Gymnasium's checker; an action moves the TCP at
    that share, and one out of the box is refused or clipped."""
    from gymnasium.utils.env_checker import check_env

    from hit_sim.env import FLAT_ENV_ID

    env = gymnasium.make(FLAT_ENV_ID, overrides=["time_limit=2"]).unwrapped
    assert env.action_space.shape == (4,) and float(env.action_space.low.min()) == -1.0
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*infinity.*")
        warnings.filterwarnings("ignore", message=".*spec.*")
        check_env(env, skip_render_check=True)
    obs, _ = env.reset(seed=0)
    speed = env.cell.world.coexistence_share  # [m/s] (the UR5e's 1 m/s times the share)
    for _ in range(30):  # a second up at the full share
        obs, *_ = env.step(np.array([0.0, 0.0, 1.0, -1.0]))
    tcp_speed = float(env.cell.trace()["tcp_speed"][-5:].mean())
    assert 0.8 * speed < tcp_speed <= 1.05 * speed
    with pytest.raises(ValueError, match=r"^action must be 4 finite numbers"):
        env.step(np.array([0.0, np.nan, 0.0, 0.0]))
