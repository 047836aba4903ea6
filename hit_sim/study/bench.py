"""How fast the testbed runs, against the physics it is built on (the command: ``python -m hit_sim.bench``).

Measured in one run on the machine at hand, each figure a median over
repeats with its spread (min..max):

* bare physics of the default work cell (``mj_step`` alone): steps/s and real-time factor;
* a closed-loop trial of each system: real-time factor, and the ratio of its
  wall time to the bare physics time of the same number of steps;
* where a trial's time goes (physics, control, trackers, human, perception, logging);
* one low-level and one high-level tracker update;
* rendering (frames/s, both views, default size) through the GL backend in use;
* sweep throughput (trials/min) with 1 worker and with every core, and the speed-up.

Targets (issue "The benchmark"): a HIT trial >= 30x real time on one core,
its wall time <= 2x its bare physics, the 150-trial ablation in < 5 min on 2
cores, and a 1 -> 2 worker speed-up >= 1.8. The report names the loop part
that costs most when a target is missed.
"""

from __future__ import annotations

import math
import os
import statistics
import tempfile
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np


def _stats(values: Sequence[float]) -> dict[str, float]:
    return {"median": float(statistics.median(values)), "min": float(min(values)), "max": float(max(values)),
            "n": len(values)}


class _BarePhysics:
    """The default work cell stepped bare, as a trial steps it: the arm moves (slow joint-velocity
    sine waves, changed every 17 steps as the 30 Hz controller would) so it stays awake, while the
    resting parts sleep, as they do in a trial."""

    def __init__(self) -> None:
        import mujoco

        from hit_sim import constants as C
        from hit_sim.cell.scene import build_model
        from hit_sim.robot.controller import ArmIndices

        self.mujoco = mujoco
        self.model = build_model()
        self.data = mujoco.MjData(self.model)
        self.arm = ArmIndices.from_model(self.model)
        self.home = self.model.key(C.HOME_KEY).id

    def _settle(self) -> None:
        self.mujoco.mj_resetDataKeyframe(self.model, self.data, self.home)
        self.mujoco.mj_step(self.model, self.data, nstep=500)  # the parts settle and fall asleep

    def moving(self, steps: int) -> float:
        """Steps per second with the arm moving."""
        mj, m, d, chunk = self.mujoco, self.model, self.data, 17
        self._settle()
        t0 = time.perf_counter()
        for k in range(steps // chunk):
            d.ctrl[self.arm.actuators] = 0.2 * np.sin(0.5 * k * chunk * m.opt.timestep + np.arange(6))
            mj.mj_step(m, d, nstep=chunk)
        return (steps // chunk) * chunk / (time.perf_counter() - t0)

    def resting(self, steps: int) -> float:
        """Steps per second with the arm held still (its velocity servos keep its tree awake)
        and the parts asleep."""
        self._settle()
        t0 = time.perf_counter()
        self.mujoco.mj_step(self.model, self.data, nstep=steps)
        return steps / (time.perf_counter() - t0)


def bench_physics(repeats: int = 5, steps: int = 5100) -> dict[str, Any]:
    """Bare ``mj_step`` rate of the default work cell, as a trial steps it (``_BarePhysics``);
    the rate with the arm held still (the parts asleep) is reported as well."""
    bare = _BarePhysics()
    moving = [bare.moving(steps) for _ in range(repeats)]
    resting = [bare.resting(steps) for _ in range(repeats)]
    s = _stats(moving)
    timestep = bare.model.opt.timestep
    return {"steps_per_s": s, "realtime_factor": float(s["median"] * timestep),
            "steps_per_s_arm_still": _stats(resting), "timestep": timestep}


def bench_trials(repeats: int = 3, time_limit: float = 60.0,
                 systems: Sequence[str] = ("hit", "coexistence", "cooperation"),
                 bare_steps: int = 5100) -> dict[str, Any]:
    """Closed-loop trials: real-time factor, wall / bare-physics ratio, and the time per loop part.

    The bare physics each trial is compared with is measured just before and just after it
    (the mean of the two rates): this machine's speed drifts within seconds, so a reference
    measured minutes apart would put the drift into the ratio. ``wall_over_trial_physics`` is
    the trial's wall time over its own time in ``mj_step`` (the contacts of a trial make its
    steps dearer than bare ones).
    """
    from hit_sim.config import Scenario
    from hit_sim.trial import run_trial

    bare = _BarePhysics()
    # A short trial first: the process's one-time costs (numba loading the compiled tracker
    # kernels, a few tenths of a second) are not a trial's.
    run_trial(Scenario(system="hit", seed=0, time_limit=1.0))
    out: dict[str, Any] = {}
    for system in systems:
        rtf, ratio, own, parts = [], [], [], []
        for seed in range(repeats):
            before = bare.moving(bare_steps)
            r = run_trial(Scenario(system=system, seed=seed, time_limit=time_limit))
            rate = 0.5 * (before + bare.moving(bare_steps))
            wall = r.timings["wall"]
            steps = r.metrics["sim_time"] / bare.model.opt.timestep
            rtf.append(r.metrics["sim_time"] / wall)
            ratio.append(wall / (steps / rate))
            own.append(wall / max(r.timings.get("physics", 0.0), 1e-9))
            parts.append({k: v / wall for k, v in r.timings.items() if k not in ("wall", "setup")})
        share = {k: float(np.median([p.get(k, 0.0) for p in parts])) for k in parts[0]}
        loop = {k: v for k, v in share.items() if k != "physics"}
        out[system] = {"realtime_factor": _stats(rtf), "wall_over_bare_physics": _stats(ratio),
                       "wall_over_trial_physics": _stats(own),
                       "time_share": share, "costliest": max(share, key=share.get),
                       "costliest_besides_physics": max(loop, key=loop.get)}
    return out


def bench_env(repeats: int = 3, time_limit: float = 30.0, vector_steps: int = 600) -> dict[str, Any]:
    """Environment steps (30 Hz ticks) per second of both Gymnasium faces, in one run: the Dict
    face under a random policy (the action space's own seeded sampler) and under the HIT system
    through the mappings; the flat face under a random policy and as a zero residual on the HIT
    system (the same trial); the native loop (``run_trial``) on the same HIT trials; and each face's
    random policy on ``gymnasium.make_vec(..., vectorization_mode="async")`` with 2 workers
    (``vector_steps`` steps of the vector, counted as steps of its environments). Medians over
    ``repeats`` seeds."""
    import gymnasium

    import hit_sim.env
    from hit_sim.config import Scenario
    from hit_sim.env import HitEnv, HitFlatEnv
    from hit_sim.trial import run_trial

    def episode(env: HitEnv, seed: int, policy: Callable[[Any], Any] | None) -> float:
        obs, _ = env.reset(seed=seed)
        act = env.system_policy() if policy is None else policy
        n, t0 = 0, time.perf_counter()
        while True:
            obs, _, term, trunc, _ = env.step(act(obs))
            n += 1
            if term or trunc:
                return n / (time.perf_counter() - t0)

    sc = Scenario(system="hit", time_limit=time_limit)
    dict_env, flat_env, residual = HitEnv(sc), HitFlatEnv(sc), HitFlatEnv(sc, residual="hit")
    dict_env.action_space.seed(0)
    flat_env.action_space.seed(0)
    zero = np.zeros(4)
    out: dict[str, list[float]] = {k: [] for k in ("random_policy_steps_per_s", "hit_policy_steps_per_s",
                                                   "flat_random_policy_steps_per_s", "flat_hit_residual_steps_per_s",
                                                   "run_trial_ticks_per_s")}
    for seed in range(repeats):
        out["random_policy_steps_per_s"].append(episode(dict_env, seed, lambda _obs: dict_env.action_space.sample()))
        out["hit_policy_steps_per_s"].append(episode(dict_env, seed, None))
        out["flat_random_policy_steps_per_s"].append(
            episode(flat_env, seed, lambda _obs: flat_env.action_space.sample()))
        out["flat_hit_residual_steps_per_s"].append(episode(residual, seed, lambda _obs: zero))
        r = run_trial(Scenario(system="hit", seed=seed, time_limit=time_limit))
        out["run_trial_ticks_per_s"].append(r.metrics["ticks"] / r.timings["wall"])
    report: dict[str, Any] = {k: _stats(v) for k, v in out.items()}
    for face, env_id in (("dict", hit_sim.env.ENV_ID), ("flat", hit_sim.env.FLAT_ENV_ID)):
        vec = gymnasium.make_vec(env_id, num_envs=2, vectorization_mode="async",
                                 overrides=[f"time_limit={time_limit}"])
        try:
            vec.action_space.seed(0)
            vec.reset(seed=0)
            t0 = time.perf_counter()
            for _ in range(vector_steps):
                vec.step(vec.action_space.sample())
            report[f"{face}_random_async2_steps_per_s"] = 2 * vector_steps / (time.perf_counter() - t0)
        finally:
            vec.close()
    report["flat_over_dict_hit"] = (report["flat_hit_residual_steps_per_s"]["median"]
                                    / report["hit_policy_steps_per_s"]["median"])
    return report


def _step_cost(strip: Callable[[Any], None], n: int = 3000) -> float:
    """Extra seconds per physics step [s] of the work cell over the cell that ``strip`` (applied to its
    MjSpec) takes a mechanism out of, both stepped from their initial state, alternating, the best
    of five each (a shared machine's load hits both alike)."""
    import mujoco

    from hit_sim.cell.scene import build_spec

    bare = build_spec()
    strip(bare)
    models = (build_spec().compile(), bare.compile())
    datas = tuple(mujoco.MjData(model) for model in models)
    best = [math.inf, math.inf]
    for _ in range(5):
        for k in range(2):
            t0 = time.perf_counter()
            mujoco.mj_step(models[k], datas[k], nstep=n)
            best[k] = min(best[k], (time.perf_counter() - t0) / n)
    return max(best[0] - best[1], 0.0)


def _without_dynamic_person(spec: Any) -> None:
    """The cell without the dynamic person (its drives, carry welds and contact sensors removed too)."""
    from hit_sim import constants as C

    for eq in list(spec.equalities):
        if eq.name in C.CARRY_WELDS:
            spec.delete(eq)
    prefixes = tuple(prefix for _, _, prefix in C.HUMAN_SEGMENTS)
    for actuator in list(spec.actuators):
        if actuator.name.startswith(prefixes):
            spec.delete(actuator)
    for sensor in list(spec.sensors):
        if sensor.name in C.HUMAN_CONTACT_SENSORS:
            spec.delete(sensor)
    for body in C.HUMAN_BODIES:
        spec.delete(spec.body(body))


def _without_part_mechanisms(spec: Any) -> None:
    """The cell with fixed seals (no slides, no locks), no guide welds and non-colliding socket walls."""
    from hit_sim import constants as C

    for eq in list(spec.equalities):
        if eq.name in (*C.SEAL_LOCKS, *C.GUIDE_WELDS):
            spec.delete(eq)
    for name in C.SEAL_JOINTS:
        spec.delete(spec.joint(name))
    for geom in spec.geoms:
        if geom.name.startswith(C.CAVITY_GEOM_PREFIXES):
            geom.contype = 0


def bench_fidelity(time_limit: float = 60.0, seed: int = 0,
                   systems: Sequence[str] = ("hit", "coexistence", "cooperation")) -> dict[str, Any]:
    """What the physical models cost a HIT trial, and actuator saturation.

    The models: docs/models.md, "Forces, sensing and commands" (the parts': docs/models.md,
    "Connectors and insertion").

    * ``contact_forces``: the HIT trial's wall time with the contact-force gating (single steps
      whenever a robot geom is near a part or the human) over its wall time without it;
    * ``ft_low_pass`` and ``ramp``: the time of the F/T read (exact-gain filter) and of the ramp
      (TCP Jacobian and rates, once per tick), per call times the calls of a trial, as a share of
      the trial's wall time;
    * ``dynamic_person``: the person's dynamic bodies (hand and forearm, upper arm, trunk, each
      driven toward its mocap target by force-bounded servos inside ``mj_step``, and their contact
      sensors): the extra time of a physics step of the work cell at rest over the same cell
      compiled without them, times the trial's physics steps, as a share of its wall time;
    * ``parts_by_contact``: the seals on their slides, the guide welds and the colliding socket walls:
      likewise, over the cell with fixed seals and no guides or walls;
    * ``saturated_steps``: per system, the physics steps in which any arm actuator's torque is at
      its limit (counted on every step: the trial is stepped singly).
    """
    import mujoco

    from hit_sim.config import Scenario
    from hit_sim.env.substeps import ContactForceHook, SubstepHook
    from hit_sim.robot.controller import ramp_rates
    from hit_sim.trial import Trial

    def hit_trial(gated: bool) -> tuple[float, Trial]:
        original = ContactForceHook.wants_fine_steps
        if not gated:
            ContactForceHook.wants_fine_steps = lambda self, model, data, tcp: False  # type: ignore[method-assign]
        try:
            trial = Trial(Scenario(system="hit", seed=seed, time_limit=time_limit))
            r = trial.run()
        finally:
            ContactForceHook.wants_fine_steps = original  # type: ignore[method-assign]
        return r.timings["wall"], trial

    walls_on, walls_off = [], []
    for _ in range(2):
        walls_off.append(hit_trial(False)[0])
        wall, trial = hit_trial(True)
        walls_on.append(wall)
    wall = statistics.median(walls_on)
    env = trial.env
    w = env.world
    m, d = w.model, w.data
    reads = env.tick + 1 + int(np.sum(env.recorder.arrays()["mode"] == 0))  # a read per tick, pushes more
    n = 2000
    t0 = time.perf_counter()
    for _ in range(n):
        d.time += m.opt.timestep
        w.perception.read_ft(d)
    ft_s = (time.perf_counter() - t0) / n
    jac = np.zeros((3, m.nv))
    qd = np.zeros(6)
    t0 = time.perf_counter()
    for _ in range(n):
        mujoco.mj_jacSite(m, d, jac, None, w.index.tcp_site)
        ramp_rates(qd + 0.1, qd, jac[:, w.arm.qvel], env.dt_tick)
    ramp_s = (time.perf_counter() - t0) / n
    arm_s = _step_cost(_without_dynamic_person)
    parts_s = _step_cost(_without_part_mechanisms)
    steps = round(float(d.time) / m.opt.timestep)
    cost = {"contact_forces": statistics.median(walls_on) / statistics.median(walls_off) - 1.0,
            "ft_low_pass": ft_s * reads / wall, "ramp": ramp_s * (env.tick + 1) / wall,
            "dynamic_person": arm_s * steps / wall, "parts_by_contact": parts_s * steps / wall}

    class _Saturation(SubstepHook):
        def __init__(self, actuators: np.ndarray) -> None:
            self.actuators, self.steps = actuators, 0

        def wants_fine_steps(self, model: mujoco.MjModel, data: mujoco.MjData, tcp: np.ndarray) -> bool:
            return True

        def after_substep(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
            a = self.actuators
            self.steps += int(np.any(np.abs(data.actuator_force[a]) >= model.actuator_forcerange[a, 1] - 1e-9))

    saturated = {}
    for system in systems:
        trial = Trial(Scenario(system=system, seed=seed, time_limit=time_limit))
        hook = _Saturation(trial.world.arm.actuators)
        trial.env.hooks = (*trial.env.hooks, hook)
        trial.run()
        saturated[system] = hook.steps
    return {"cost_share_of_hit_trial": cost, "total_cost": float(sum(cost.values())),
            "saturated_steps": saturated, "time_limit": time_limit, "seed": seed}


def bench_trackers() -> dict[str, Any]:
    from hit_sim.intention.bench import benchmark_updates

    return benchmark_updates()


def bench_render(frames: int = 60) -> dict[str, Any]:
    from hit_sim.cell.scene import build_model
    from hit_sim.config import OutputConfig
    from hit_sim.render import benchmark_render, ensure_gl_backend

    try:
        backend = ensure_gl_backend()
        result = benchmark_render(build_model(), OutputConfig(), frames=frames)
        result["backend"] = backend
        return result
    except Exception as exc:  # a missing GL stack is a finding, not a crash of the benchmark
        return {"error": f"{type(exc).__name__}: {exc}"}


def bench_sweep(trials: int = 18, time_limit: float = 20.0, repeats: int = 2) -> dict[str, Any]:
    """Trials per minute with 1 worker and with every core, on the same small sweep, and how
    much longer one trial takes while every core runs one (``trial_slowdown_all_cores``).

    Throughput counts from the sweep's start to its last trial's record; the reports written
    after the trials (``reports_s``: tables and the summary figure) do not depend on the
    worker count and are reported apart.

    A one-trial sweep runs first, untimed: it starts the process pool's fork server (which
    imports hit_sim and loads the compiled kernels once per sweep process), a one-time cost
    that would otherwise count against whichever run came first. The worker counts then
    alternate, ``repeats`` times each; the figures are medians.
    """
    from hit_sim.study.sweep import run_sweep, sweep_from_dict

    def spec_for(count: int):  # noqa: ANN202 - a SweepSpec
        return sweep_from_dict({"name": "bench", "base": {"system": "hit", "time_limit": time_limit,
                                                          "output": {"figures": False}},
                                "grid": {"system": ["hit", "coexistence", "cooperation"]},
                                "seeds": {"start": 0, "count": count}}, "<bench>")

    cores = os.cpu_count() or 1
    counts = sorted({1, cores})
    rates: dict[int, list[float]] = {w: [] for w in counts}
    trial_walls: dict[int, list[float]] = {w: [] for w in counts}
    report_s: list[float] = []
    with tempfile.TemporaryDirectory() as tmp:
        run_sweep(sweep_from_dict({"name": "warm", "base": {"system": "hit", "time_limit": 1.0,
                                                            "output": {"figures": False}}}, "<bench>"),
                  os.path.join(tmp, "warm"), workers=1)
        for rep in range(repeats):
            for workers in counts:
                done: list[float] = []
                t0 = time.perf_counter()
                rows = run_sweep(spec_for(max(1, trials // 3)), os.path.join(tmp, f"w{workers}-{rep}"),
                                 workers=workers, on_trial=lambda *_, done=done: done.append(time.perf_counter()))
                end = time.perf_counter()
                # Throughput over the trials (start to the last trial's record); the reports
                # written after them (tables, the summary figure) are a fixed cost per sweep.
                rates[workers].append(60.0 * len(rows) / (done[-1] - t0))
                report_s.append(end - done[-1])
                trial_walls[workers].extend(float(r["wall_time_s"]) for r in rows)
    result: dict[str, Any] = {"cores": cores}
    for workers in counts:
        result[f"trials_per_min_{workers}w"] = float(statistics.median(rates[workers]))
    result["speedup"] = result[f"trials_per_min_{cores}w"] / result["trials_per_min_1w"]
    # How much slower one trial runs while the other cores run trials too (the machine's own
    # scaling: shared caches, memory bandwidth, a shared host), from the trials' own wall times.
    result["trial_slowdown_all_cores"] = (statistics.median(trial_walls[cores])
                                          / statistics.median(trial_walls[1]))
    result["reports_s"] = float(statistics.median(report_s))
    return result


def bench_ssm(repeats: int = 3, time_limit: float = 60.0, seed: int = 0) -> dict[str, Any]:
    """The cost of speed and separation monitoring (docs/ssm.md, "Cost"): ``hit`` against ``hit_ssm``
    on the same seed.

    The monitor runs in every trial (its S_p and violation metrics are every system's); its own
    time is the timer's ``ssm`` part (the separation query, the Jacobians, S_p). Reported: that
    share of each trial's wall time, and the wall time of ``hit_ssm`` over ``hit`` (which also
    holds the behaviour's change: the monitored robot moves at other speeds). Medians of
    ``repeats`` alternating pairs.
    """
    from hit_sim.config import Scenario
    from hit_sim.trial import run_trial

    run_trial(Scenario(system="hit", seed=0, time_limit=1.0))  # the process's one-time costs first
    walls: dict[str, list[float]] = {"hit": [], "hit_ssm": []}
    shares: dict[str, list[float]] = {"hit": [], "hit_ssm": []}
    for _ in range(repeats):
        for system in walls:
            r = run_trial(Scenario(system=system, seed=seed, time_limit=time_limit))
            walls[system].append(r.timings["wall"])
            shares[system].append(r.timings.get("ssm", 0.0) / r.timings["wall"])
    ratio = [b / a for a, b in zip(walls["hit"], walls["hit_ssm"], strict=True)]
    return {"wall_s": {k: _stats(v) for k, v in walls.items()},
            "ssm_share": {k: _stats(v) for k, v in shares.items()},
            "wall_ratio_hit_ssm_over_hit": _stats(ratio)}


def run_all(quick: bool = False, progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    say = progress or (lambda _msg: None)
    from hit_sim import __version__
    from hit_sim.versions import machine, result_versions

    report: dict[str, Any] = {"machine": {"cpus": os.cpu_count(), "cpu": machine(), "hit_sim": __version__,
                                          **result_versions()}}
    say("physics")
    report["physics"] = bench_physics(repeats=3 if quick else 5)
    say("trials")
    report["trials"] = bench_trials(repeats=1 if quick else 3, time_limit=20.0 if quick else 60.0)
    say("ssm")
    report["ssm"] = bench_ssm(repeats=1 if quick else 3, time_limit=20.0 if quick else 60.0)
    say("environment")
    report["env"] = bench_env(repeats=1 if quick else 3, time_limit=10.0 if quick else 30.0,
                              vector_steps=150 if quick else 600)
    say("fidelity")
    report["fidelity"] = bench_fidelity(time_limit=20.0 if quick else 60.0)
    say("trackers")
    report["trackers"] = bench_trackers()
    say("render")
    report["render"] = bench_render(frames=20 if quick else 60)
    say("sweep")
    report["sweep"] = bench_sweep(trials=6 if quick else 18, time_limit=10.0 if quick else 20.0,
                                  repeats=1 if quick else 2)
    report["targets"] = _targets(report)
    return report


def _targets(report: dict[str, Any]) -> dict[str, Any]:
    hit = report["trials"].get("hit")
    t: dict[str, Any] = {}
    if hit:
        rtf = hit["realtime_factor"]["median"]
        ratio = hit["wall_over_bare_physics"]["median"]
        t["hit_realtime_30x"] = {"value": rtf, "met": rtf >= 30.0}
        t["hit_wall_le_2x_physics"] = {"value": ratio, "met": ratio <= 2.0}
        if not (rtf >= 30.0 and ratio <= 2.0):
            t["costliest_part"] = (f"{hit['costliest']}; of the rest of the loop (besides MuJoCo's step): "
                                   f"{hit['costliest_besides_physics']}")
        # The ablation: 150 trials of the three systems' mean simulated length on every core, at
        # the systems' mean wall time per simulated second (the harmonic mean of their speeds).
        mean_rtf = 1.0 / float(np.mean([1.0 / v["realtime_factor"]["median"]
                                        for v in report["trials"].values()]))
        sweep = report.get("sweep", {})
        speedup = sweep.get("speedup", 1.0)
        est_trial_s = 81.3  # [s] mean simulated length of an ablation trial (the README's run)
        est = 150 * est_trial_s / mean_rtf / max(speedup, 1e-9)
        t["ablation_under_5_min_estimate"] = {"value_s": est, "met": est < 300.0}
    if "ssm" in report:
        share = report["ssm"]["ssm_share"]["hit_ssm"]["median"]
        t["ssm_monitoring_le_15pct"] = {"value": share, "met": share <= 0.15}
    env = report.get("env", {})
    if "flat_over_dict_hit" in env:
        t["flat_face_costs_no_more_than_dict"] = {"value": env["flat_over_dict_hit"],
                                                  "met": env["flat_over_dict_hit"] >= 0.95}
    if "speedup" in report.get("sweep", {}):
        sp = report["sweep"]["speedup"]
        t["sweep_speedup_1_to_2"] = {"value": sp, "met": sp >= 1.8}
    return t


def format_report(r: dict[str, Any]) -> str:
    lines = [f"hit_sim {r['machine']['hit_sim']} benchmark on {r['machine']['cpus']} CPUs, "
             f"MuJoCo {r['machine']['mujoco']}, Python {r['machine']['python']}"]
    ph = r["physics"]
    s = ph["steps_per_s"]
    lines.append(f"bare physics (arm moving, resting parts asleep): {s['median']:.0f} steps/s "
                 f"({s['min']:.0f}..{s['max']:.0f}), {ph['realtime_factor']:.1f}x real time; "
                 f"arm still {ph['steps_per_s_arm_still']['median']:.0f} steps/s")
    for system, v in r["trials"].items():
        rt, ra, ro = v["realtime_factor"], v["wall_over_bare_physics"], v["wall_over_trial_physics"]
        share = ", ".join(f"{k} {100 * x:.0f}%" for k, x in sorted(v["time_share"].items(), key=lambda kv: -kv[1]))
        lines.append(f"trial {system}: {rt['median']:.1f}x real time ({rt['min']:.1f}..{rt['max']:.1f}); "
                     f"wall/bare physics {ra['median']:.2f} ({ra['min']:.2f}..{ra['max']:.2f}), "
                     f"wall/own physics {ro['median']:.2f}; time: {share}")
    ss = r.get("ssm")
    if ss:
        lines.append(f"speed and separation monitoring: {100 * ss['ssm_share']['hit_ssm']['median']:.1f}% "
                     f"of a hit_ssm trial's wall time ({100 * ss['ssm_share']['hit']['median']:.1f}% of hit's, "
                     f"which evaluates S_p too); wall hit_ssm / hit "
                     f"{ss['wall_ratio_hit_ssm_over_hit']['median']:.2f} on the same seed")
    ev = r["env"]
    lines.append(f"environment: {ev['random_policy_steps_per_s']['median']:.0f} steps/s under a random policy, "
                 f"{ev['hit_policy_steps_per_s']['median']:.0f} under the HIT system (Gymnasium face); "
                 f"run_trial {ev['run_trial_ticks_per_s']['median']:.0f} ticks/s")
    if "flat_random_policy_steps_per_s" in ev:
        lines.append(f"flat face: {ev['flat_random_policy_steps_per_s']['median']:.0f} steps/s under a random policy, "
                     f"{ev['flat_hit_residual_steps_per_s']['median']:.0f} as a zero residual on HIT "
                     f"({ev['flat_over_dict_hit']:.2f}x the Dict face's HIT); 2 async workers, random: Dict "
                     f"{ev['dict_random_async2_steps_per_s']:.0f}, flat {ev['flat_random_async2_steps_per_s']:.0f} "
                     "steps/s")
    fi = r.get("fidelity")
    if fi:
        cost = ", ".join(f"{k} {100 * v:.1f}%" for k, v in fi["cost_share_of_hit_trial"].items())
        sat = ", ".join(f"{k} {v}" for k, v in fi["saturated_steps"].items())
        lines.append(f"physical fidelity: cost on a HIT trial {cost} (total "
                     f"{100 * fi['total_cost']:.1f}%); saturated actuator steps per trial: {sat}")
    tr = r["trackers"]
    lines.append(f"tracker updates: low {tr['low_update_ms']:.3f} ms, high {tr['high_update_ms']:.3f} ms (median)")
    rd = r["render"]
    if "error" in rd:
        lines.append(f"render: unavailable ({rd['error']})")
    else:
        lines.append(f"render: {rd['render_fps']:.1f} frames/s, {rd['views']} views of "
                     f"{rd['width']}x{rd['height']} ({rd.get('backend', '?')})")
    sw = r["sweep"]
    per = ", ".join(f"{k.split('_')[-1]} {v:.1f}" for k, v in sw.items() if k.startswith("trials_per_min"))
    lines.append(f"sweep: trials/min {per}; speed-up {sw['speedup']:.2f}; one trial runs "
                 f"{sw.get('trial_slowdown_all_cores', float('nan')):.2f}x as long with every core busy; "
                 f"reports after the trials {sw.get('reports_s', float('nan')):.1f} s")
    for name, v in r["targets"].items():
        if isinstance(v, dict):
            val = f"{v['value']:.2f}" if "value" in v else f"{v['value_s']:.0f} s"
            lines.append(f"target {name}: {'met' if v['met'] else 'MISSED'} ({val})")
        else:
            lines.append(f"target missed; costliest part of a HIT trial: {v}")
    return "\n".join(lines)
