"""What a robot-learning user relies on: the reward without a loophole, the safety cost, the
registered limits, action repeats, pools of people with a train/test split, copies of a running
environment, the dm_control viewer's loader and the residual on the HIT system."""

from __future__ import annotations

import copy
import pickle
import warnings

import gymnasium
import numpy as np
import pytest

import hit_sim.env
from hit_sim.env import FLAT_ENV_ID, HitEnv, HitFlatEnv
from hit_sim.env.dm import HitDmEnv
from hit_sim.env.gym_env import split_subjects
from hit_sim.env.interface import ACTION_FIELDS
from hit_sim.env.reward import waiting_distance
from hit_sim.errors import ConfigError
from hit_sim.scenario import load_scenario
from hit_sim.trial import run_trial


def _idle(**flags: int) -> dict[str, np.ndarray | int]:
    action: dict[str, np.ndarray | int] = {f.name: (0 if f.discrete else np.zeros(f.shape)) for f in ACTION_FIELDS}
    action.update(flags)
    return action


def _play(env: HitEnv, policy=None, seed: int = 0) -> tuple[float, float, dict]:  # noqa: ANN001
    """The return, the cost and the last info of one episode (``policy`` None: the system's own)."""
    obs, _ = env.reset(seed=seed)
    policy = policy or env.system_policy()
    ret = cost = 0.0
    while True:
        obs, r, term, trunc, info = env.step(policy(obs))
        ret += r
        cost += info["cost"]
        if term or trunc:
            return ret, cost, info


@pytest.mark.slow
def test_no_constant_policy_scores_better_than_the_hit_system() -> None:
    """The loophole is closed: an idle robot that says it is busy (the person waits for it) scored
    exactly 0, better than the HIT system's few latches; now waiting while pairs are left costs."""
    overrides = ["time_limit=60"]
    env = HitEnv(overrides=overrides)
    hit = _play(env)[0]
    constant = {name: _play(HitEnv(overrides=overrides), lambda obs, f=flags: _idle(**f))[0]
                for name, flags in (("idle", {}), ("busy", {"busy": 1}), ("push", {"push": 1}),
                                    ("guided", {"guided": 1}), ("mode", {"mode": 1}))}
    assert hit > 0.0, hit
    assert all(r < hit for r in constant.values()), (hit, constant)
    # Waiting busy costs the cell's time and nothing else: 60 s at 0.01 a second.
    assert constant["busy"] == pytest.approx(-0.6, abs=1e-9)


def test_giving_up_costs_the_pairs_left() -> None:
    """The person's giving up ends the episode with the failure cost of each pair left."""
    env = HitEnv(overrides={"time_limit": 5.0, "reward.separation": 0.0})
    env.reset(seed=0)
    env.cell.world.human.state.done = True  # the person gives up at once (the robot is not busy)
    _, r, term, _, info = env.step(_idle())
    assert term and info["termination"] == "gave_up"
    assert r == pytest.approx(-4 * 1.0 - 0.01 * env.cell.world.data.time, abs=1e-12)  # (17 steps of 2 ms)


def test_the_dense_reward_adds_a_potential_term_that_telescopes() -> None:
    """The dense variant adds reach * (d_before - d_after) each tick: over an episode that sums to
    reach * (d_0 - d_T) whatever the policy did (Ng et al. 1999), and it pays for approaching the
    part the person has aligned."""
    sc = load_scenario("scenarios/cooperation.yaml", ["time_limit=20", "seed=1"])
    sparse, dense = HitEnv(sc), HitEnv(sc, overrides={"reward.variant": "dense", "reward.reach": 2.0})
    rng = np.random.default_rng(0)
    obs_s, _ = sparse.reset()
    dense.reset()
    d0 = waiting_distance(dense.cell)
    policy = sparse.system_policy()
    rs, rd, waited = [], [], 0
    while True:
        a = policy(obs_s)
        a["velocity"] = a["velocity"] + rng.normal(0.0, 0.01, 3)  # the same actions on both
        obs_s, r1, term, trunc, _ = sparse.step(a)
        _, r2, *_ = dense.step(a)
        rs.append(r1)
        rd.append(r2)
        waited += waiting_distance(dense.cell) > 0.0
        if term or trunc:
            break
    assert waited > 30  # a part waited for the robot on some ticks
    assert sum(rd) - sum(rs) == pytest.approx(2.0 * (d0 - waiting_distance(dense.cell)), abs=1e-9)
    assert dense.reward.shaping == pytest.approx(sum(rd) - sum(rs), abs=1e-9)
    assert any(abs(b - a) > 1e-4 for a, b in zip(rs, rd, strict=True))


@pytest.mark.slow
def test_the_cost_counts_the_ticks_over_each_safety_limit() -> None:
    """``info["cost"]`` each tick is the weighted sum of its terms; the episode's cost is their sum.
    A guided press's impact passes the 150 N tool force limit for some milliseconds: a cost tick."""
    sc = load_scenario("scenarios/cooperation.yaml", ["time_limit=25", "seed=0"])
    env = HitEnv(sc, overrides={"cost.part_force": 2.0})
    obs, _ = env.reset()
    policy = env.system_policy()
    total, ticks = 0.0, 0
    while True:
        obs, _, term, trunc, info = env.step(policy(obs))
        assert info["cost"] == sum(info["costs"].values())
        assert set(info["costs"]) == {"contact", "separation", "part_force"}
        total += info["cost"]
        ticks += info["costs"]["part_force"] > 0
        if term or trunc:
            break
    metrics = info["metrics"]
    assert ticks > 0 and metrics["cost_part_force"] == 2.0 * ticks
    assert metrics["cost"] == pytest.approx(total) == sum(metrics[f"cost_{k}"] for k in info["costs"])
    assert metrics["max_part_force"] > 150.0


def test_registered_with_the_default_episode_length() -> None:
    for env_id in (hit_sim.env.ENV_ID, FLAT_ENV_ID):
        assert gymnasium.spec(env_id).max_episode_steps == 7200 == hit_sim.env.MAX_EPISODE_STEPS
    env = gymnasium.make(FLAT_ENV_ID, overrides=["time_limit=1"], action_repeat=2)
    assert env.spec.max_episode_steps == 7200 and env.unwrapped.action_repeat == 2


def test_action_repeat_plays_each_action_for_that_many_ticks() -> None:
    """With action_repeat 3 a step is three ticks of the same action: the same episode as three
    one-tick steps, its reward and cost the ticks' sums; a step stops where the episode ends."""
    rng = np.random.default_rng(4)
    actions = [np.append(rng.uniform(-1, 1, 3), -1.0) for _ in range(11)]
    one, three = HitFlatEnv(overrides={"time_limit": 1.0}), HitFlatEnv(overrides={"time_limit": 1.0}, action_repeat=3)
    one.reset(seed=2)
    three.reset(seed=2)
    for a in actions:
        rewards = []
        for _ in range(3):
            obs1, r, term1, trunc1, _ = one.step(a)
            rewards.append(r)
            if term1 or trunc1:
                break
        obs3, r3, term3, trunc3, _ = three.step(a)
        assert r3 == pytest.approx(sum(rewards), abs=1e-12)
        assert all(np.array_equal(obs1[k], obs3[k]) for k in obs1)
        if trunc3:
            break
    assert trunc1 and trunc3 and three.cell.tick == one.cell.tick == 29
    with pytest.raises(ConfigError, match=r"^action_repeat must be a whole number >= 1 \(got 0\)$"):
        HitEnv(action_repeat=0)


def test_a_pool_of_subjects_with_a_train_and_test_split() -> None:
    """A pool is sampled per episode from the environment's generator; the split is decided by a
    person's name alone (its hash), so it stays as a population grows."""
    names = ("s1", "s2", "s3", "s4", "s5")
    assert split_subjects(names, "test") == ("s1", "s3") and split_subjects(names, "train") == ("s2", "s4", "s5")
    assert split_subjects(("s2", "s1"), "test") == ("s1",)
    env = HitEnv(overrides={"time_limit": 0.5}, subjects="all", split="train")
    met = []
    for seed in range(12):
        env.reset(seed=seed if seed == 0 else None)
        met.append(env.cell.scenario.human.subject)
    assert set(met) == {"s2", "s4", "s5"}
    again = HitEnv(overrides={"time_limit": 0.5}, subjects="all", split="train")
    assert [again.reset(seed=0 if i == 0 else None) and again.cell.scenario.human.subject for i in range(12)] == met
    env.reset(seed=1, options={"subject": "s1"})  # an option names the subject: the pool is not drawn
    assert env.cell.scenario.human.subject == "s1"
    with pytest.raises(ConfigError, match=r"^split must be one of train, test or None \(got 'val'\)$"):
        HitEnv(subjects="all", split="val")
    with pytest.raises(ConfigError, match=r"^split 'test' holds none of the subjects \['s2'\]"):
        HitEnv(subjects=["s2"], split="test")
    with pytest.raises(ConfigError, match=r"^subjects: unknown subject 's9'"):
        HitEnv(subjects=["s1", "s9"])
    with pytest.raises(ConfigError, match=r"^split needs a pool of subjects"):
        HitEnv(split="train")


@pytest.mark.parametrize("how", ["pickle", "deepcopy"])
def test_a_running_environment_copies_to_the_same_episode(how: str) -> None:
    """A copy after reset and some steps (the person's routine is a generator, which cannot be
    pickled: the copy replays the episode's actions) goes on exactly as the original does."""
    env = HitEnv(overrides={"time_limit": 3.0}, subjects="all")
    env.action_space.seed(3)
    env.reset(seed=5)
    for _ in range(20):
        env.step(env.action_space.sample())
    twin = pickle.loads(pickle.dumps(env)) if how == "pickle" else copy.deepcopy(env)
    assert twin.cell.tick == env.cell.tick and twin.cell.scenario == env.cell.scenario
    for _ in range(25):
        a = env.action_space.sample()
        o1, r1, *_ = env.step(a)
        o2, r2, *_ = twin.step(a)
        assert r1 == r2 and all(np.array_equal(o1[k], o2[k]) for k in o1)
    # The generator goes on from the same state: the next episodes' seeds and subjects agree.
    env.reset()
    twin.reset()
    assert twin.cell.scenario == env.cell.scenario
    assert pickle.loads(pickle.dumps(HitEnv(overrides={"time_limit": 1.0}))).cell.world is None  # before reset


def test_the_dm_env_works_with_the_dm_control_viewer_loader() -> None:
    """dm_control's viewer reads ``physics`` before it resets the environment and steps it with its
    default action: the same path, without a window."""
    from dm_control.viewer import runtime

    env = HitDmEnv(overrides={"time_limit": 1.0}, seed=7)
    ptr = env.physics.data.ptr  # before any reset, as the viewer's loader does
    assert env.physics.model.nq > 0
    rt = runtime.Runtime(environment=env)
    rt.tick(0.2, paused=False)
    assert env.physics.data.ptr is ptr  # the episode the physics showed is the one that started
    assert env.physics.data.time > 0.1 and env.cell.scenario.seed == 7
    assert np.isfinite(env.cost) and "cost" in env.metrics()


@pytest.mark.slow
def test_a_zero_residual_on_the_hit_system_is_the_hit_system() -> None:
    """``residual="hit"``: the flat action corrects the HIT system's velocity commands; a zero
    action gives the HIT system's own trial, to the bit."""
    sc = load_scenario("scenarios/hit.yaml", ["time_limit=20", "seed=0"])
    env = HitFlatEnv(sc, residual="hit")
    env.reset()
    while True:
        _, _, term, trunc, info = env.step(np.zeros(4))
        if term or trunc:
            break
    ref = run_trial(sc)
    assert {k: v for k, v in info["metrics"].items() if not k.startswith("cost")} == ref.metrics
    assert info["residual_ticks"] > 100
    nudged = HitFlatEnv(sc, residual="hit")
    nudged.reset()
    for _ in range(150):
        nudged.step(np.array([0.5, 0.0, 0.0, -1.0]))
    assert not np.array_equal(nudged.cell.trace()["tcp"], ref.trace["tcp"][:150])
    with pytest.raises(ConfigError, match=r"^residual must be None or 'hit' \(got 'coop'\)$"):
        HitFlatEnv(residual="coop")


def test_episodes_export_as_a_minari_dataset_that_loads_back(tmp_path, monkeypatch) -> None:  # noqa: ANN001
    """HIT's and cooperation's episodes as Minari datasets: observations (one more than actions),
    actions inside the action space, rewards, and the intentions and the cost in the step infos;
    loaded back through Minari, with the environment they came from."""
    import minari

    from hit_sim.env.dataset import export_minari

    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path))
    for system in ("hit", "cooperation"):
        export_minari(f"hit_sim/{system}-test-v0", system, seeds=[0, 1], subjects=["s2"], overrides=["time_limit=2"])
        ds = minari.load_dataset(f"hit_sim/{system}-test-v0")
        assert ds.total_episodes == 2 and ds.total_steps == 2 * 60
        env = ds.recover_environment()
        ep = next(ds.iterate_episodes())
        assert ep.observations["tcp_pos"].shape == (61, 3) and ep.actions["velocity"].shape == (60, 3)
        assert ep.rewards.shape == (60,) and bool(ep.truncations[-1]) and not ep.terminations.any()
        assert set(ep.infos) == {"gt_low", "gt_high", "cost"} and ep.infos["gt_low"].shape == (61,)
        assert ep.infos["gt_low"][0] == 4  # the person starts at rest (the preparation area)
        space = env.action_space
        for t in range(60):  # every stored action lies in the action space
            a = {k: np.asarray(v[t], dtype=space[k].dtype).reshape(space[k].shape) for k, v in ep.actions.items()}
            assert space.contains(a), (t, a)
        # The same episode replayed from its seed gives the stored observations.
        obs, _ = env.reset(seed=0, options={"subject": "s2"})
        assert np.array_equal(obs["tcp_pos"], ep.observations["tcp_pos"][0])


def test_ppo_trains_on_the_flat_face_from_the_example(tmp_path) -> None:  # noqa: ANN001
    """The example's stable-baselines3 PPO trains a few hundred steps on the flat face without error,
    saves its model and scores it on the test people."""
    import subprocess
    import sys
    from pathlib import Path

    example = Path(__file__).resolve().parents[1] / "examples" / "train_ppo.py"
    proc = subprocess.run([sys.executable, str(example), "--steps", "512", "--n-steps", "128", "--time-limit", "5",
                           "--eval-episodes", "1", "--out", str(tmp_path)], capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.startswith("test people, 1 episodes: return ") and (tmp_path / "model.zip").is_file()


@pytest.mark.slow
def test_a_zero_residual_is_the_hit_system_at_any_action_repeat() -> None:
    """The HIT system decides every tick also inside an action repeat: with action_repeat 3 a zero
    residual is still run_trial's HIT trial, and residual_ticks counts ticks, not steps."""
    sc = load_scenario("scenarios/hit.yaml", ["time_limit=20", "seed=0"])
    env = HitFlatEnv(sc, residual="hit", action_repeat=3)
    env.reset()
    steps = 0
    while True:
        _, _, term, trunc, info = env.step(np.zeros(4))
        steps += 1
        if term or trunc:
            break
    ref = run_trial(sc)
    assert {k: v for k, v in info["metrics"].items() if not k.startswith("cost")} == ref.metrics
    assert steps == 200 and info["residual_ticks"] > steps


def test_the_faces_refuse_what_they_cannot_honour_in_one_line() -> None:
    """A registered step limit shorter than the scenario's episode (it cut a 300 s trial at 240 s
    without its record: now warned), a flat step before reset or with a mapping, Dict actions outside the space,
    and a bad override named as the environment's own."""
    from hit_sim.errors import HitSimError

    env = gymnasium.make(FLAT_ENV_ID, overrides=["time_limit=300"])
    with pytest.warns(UserWarning, match=r"^time_limit 300 s is 9000 steps, more than the registered "
                                         r"max_episode_steps 7200: unless gymnasium.make got max_episode_steps=9000"):
        env.reset(seed=0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        gymnasium.make(FLAT_ENV_ID, overrides=["time_limit=300"], action_repeat=2).reset(seed=0)  # 4500 steps
        HitFlatEnv(overrides=["time_limit=300"]).reset(seed=0)  # not made by make: no TimeLimit to cut it
    flat = HitFlatEnv(overrides={"time_limit": 1.0})
    with pytest.raises(HitSimError, match=r"^step\(\) needs reset\(\) first$"):
        flat.step(np.zeros(4))
    flat.reset(seed=0)
    with pytest.raises(ValueError, match=r"^action must be 4 finite numbers in \[-1, 1\] \(got \{"):
        flat.step({"velocity": np.zeros(3)})
    dict_env = HitEnv(overrides={"time_limit": 1.0})
    dict_env.reset(seed=0)
    good = _idle()
    for bad, message in (({**good, "bogus": 1}, r"^action has an unknown field 'bogus'"),
                         ({**good, "use_target": 0.7}, r"^action use_target must be a whole number, got 0.7$"),
                         ({**good, "target": np.array([100.0, 0.0, 0.0])}, r"^action target must lie in \[-2.0, 2.0\]"),
                         ({**good, "push_floor_z": np.array([-1.0])}, r"^action push_floor_z must lie in \[0.0, 2.0\]"),
                         (np.zeros(4), r"^action must be a mapping of use_target, target")):
        with pytest.raises(ValueError, match=message):
            dict_env.step(bad)
    with pytest.raises(ConfigError, match=r"^overrides: foo: unknown key"):
        HitEnv(overrides=["foo=1"])


def test_a_first_reset_without_a_seed_is_the_scenarios_episode() -> None:
    """The environment's generator starts from the scenario's seed when the first reset names none,
    so a pool's first person and every later seed are the same in every process."""
    draws = []
    for _ in range(2):
        env = HitEnv(overrides={"time_limit": 0.5}, subjects="all")
        people = []
        for _ in range(4):
            env.reset()
            people.append((env.cell.scenario.human.subject, env.cell.scenario.seed))
        draws.append(people)
    assert draws[0] == draws[1] and draws[0][0][1] == 0
