"""Recorded sessions as one dataset: a sweep's trials, tick by tick, in one HDF5 file.

``python -m hit_sim.record SWEEP.yaml --out recordings.h5`` runs a sweep's trials (seeded, so the
same trials a ``hit_sim.sweep`` of that file runs) and writes, per trial and 30 Hz tick, what a
tracking researcher needs: what the robot perceived of the person (the tracked wrist and every
tracked keypoint), the ground-truth intentions at both levels, the trackers' posteriors, the
robot's state, and the events (the person's picks, placements, re-alignments, grips and releases;
the robot's pushes). Each trial carries its subject and the subject's split.

The format is plain HDF5 (h5py), readable without hit_sim (chosen over Minari's: these are
recordings of the person, with no learner's actions to pair with; ``hit_sim.env.dataset`` writes
Minari for the robot's side):

- root attributes: ``format`` ("hit_sim-recordings"), ``version`` (1), ``dt`` (the tick [s]),
  ``low_labels``, ``high_labels``, ``keypoint_names``, ``hit_sim_version``;
- ``trials/<index>`` (zero-padded, the sweep's order), attributes ``trial_id``, ``system``,
  ``subject``, ``seed``, ``split``, ``task_sequence``, ``termination``, ``completion_time``;
  datasets over its T ticks: ``t`` (T,), ``wrist_tracked`` (T, 3; NaN until tracked),
  ``keypoints_tracked`` (T, K, 3; NaN where not yet tracked), ``gt_low`` / ``gt_high`` (T,)
  indices into the labels (-1 none), ``p_low`` (T, 6), ``p_high`` (T, 2), ``tcp`` (T, 3),
  ``grasp`` (T, 3: the Hand-E body's site, the failure-recovery goal's centre),
  ``joint_pos`` (T, 6), ``mode`` (T,); events ``event_t``, ``event_kind`` (bytes), ``event_part``
  (0-based, -1 none), pushes ``push_t``, ``push_part``, ``push_success``.

Splits are by subject, from its name alone (:func:`subject_split`), so every trial of a person
lies in one split and a person keeps its split as a population grows.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from hit_sim import constants as C
from hit_sim.errors import ConfigError, OutputError

FORMAT = "hit_sim-recordings"
VERSION = 1
SPLITS = ("train", "validation", "test")
EVENT_ARRAYS = ("event_t", "event_kind", "event_part", "push_t", "push_part", "push_success")
TRIAL_ATTRS = ("trial_id", "system", "subject", "seed", "split", "task_sequence", "termination", "completion_time")
TICK_ARRAYS = ("t", "wrist_tracked", "keypoints_tracked", "gt_low", "gt_high", "p_low", "p_high", "tcp",
               "grasp", "joint_pos", "mode")


def subject_split(name: str) -> str:
    """The split of a person by its name (:func:`hit_sim.human.population.person_split`: test,
    validation or train; the environments' test people are the same)."""
    from hit_sim.human.population import person_split

    return person_split(name)


def record_trial(scenario_dict: Mapping[str, Any]) -> dict[str, Any]:
    """Play one trial (a resolved scenario as ``scenario_to_dict`` gives it) and return its recording:
    ``arrays`` (the tick arrays and the events), ``attrs``. The trial is the sweep's, to the bit."""
    from hit_sim.env.cell import CellEnv
    from hit_sim.scenario import scenario_from_dict
    from hit_sim.systems import SystemPolicy

    env = CellEnv(scenario_from_dict(scenario_dict, "<recorded trial>"))
    obs = env.reset()
    policy = SystemPolicy(env.world.make_system(), env.dt_tick)
    k = len(C.HUMAN_KEYPOINTS)
    keypoints, grasp = [], []
    grasp_site = env.world.index.grasp_site
    while True:
        est = env.keypoint_estimate  # what the cameras' tracks said at this tick
        keypoints.append(est.positions.copy() if est is not None else np.full((k, 3), np.nan))
        grasp.append(env.world.data.site_xpos[grasp_site].copy())  # the failure-recovery goal's centre
        step = env.step(policy(obs))
        if step.terminated or step.truncated:
            break
        obs = step.observation
    trace = env.trace()
    metrics = env.metrics(trace)
    w = env.world
    human_events = list(w.human.events)
    pushes = w.insertion.events
    arrays = {
        "t": trace["t"], "wrist_tracked": trace["wrist_tracked"], "keypoints_tracked": np.stack(keypoints),
        "gt_low": trace["gt_low"], "gt_high": trace["gt_high"], "p_low": trace["p_low"], "p_high": trace["p_high"],
        "tcp": trace["tcp"], "grasp": np.stack(grasp), "joint_pos": trace["qpos"][:, w.arm.qpos],
        "mode": trace["mode"],
        "event_t": np.array([e.t for e in human_events], float),
        "event_kind": np.array([e.kind.encode() for e in human_events], dtype="S16"),
        "event_part": np.array([-1 if e.part is None else e.part for e in human_events], np.int64),
        "push_t": np.array([e.t for e in pushes], float), "push_part": np.array([e.part for e in pushes], np.int64),
        "push_success": np.array([e.success for e in pushes], bool),
    }
    attrs = {"system": metrics["system"], "subject": metrics["subject"], "seed": int(metrics["seed"]),
             "split": subject_split(str(metrics["subject"])), "task_sequence": np.array(metrics["task_sequence"]),
             "termination": metrics["termination"], "completion_time": float(metrics["completion_time"])}
    return {"arrays": arrays, "attrs": attrs}


def _record_payload(payload: Mapping[str, Any]) -> dict[str, Any]:
    """The executors' task: a recording, or the trial's error as one line (the file is then not written)."""
    try:
        return record_trial(payload)
    except Exception as exc:  # noqa: BLE001 - reported as this trial's one-line error
        return {"error": f"{type(exc).__name__}: {' '.join(str(exc).split())[:300]}"}


def record_sweep(sweep: str | Path, out: str | Path, *, workers: int | None = None, executor: str = "process",
                 ray_address: str | None = None,
                 on_trial: Callable[[int], None] | None = None) -> int:
    """Record every trial of the sweep file ``sweep`` into the HDF5 file ``out`` (written whole, or
    not at all); returns the number of trials.

    Raises:
        ConfigError: a bad sweep file or executor option, or an ``out`` that exists (one line).
        OutputError: a trial that failed (no file is written) or ``out`` that cannot be written.
    """
    import h5py

    from hit_sim import __version__
    from hit_sim.intention.two_level import HIGH_LABELS, LOW_LABELS
    from hit_sim.study.executors import WorkerLost, make_executor
    from hit_sim.study.sweep import expand, load_sweep

    out = Path(out)
    if out.exists() or out.is_symlink():
        raise ConfigError(f"--out {out} exists (expected a new file: recordings are not overwritten)")
    if out.suffix not in (".h5", ".hdf5"):
        raise ConfigError(f"--out {out}: expected a file name ending in .h5 or .hdf5")
    if not out.parent.is_dir():
        raise ConfigError(f"--out {out}: the folder {out.parent} does not exist")
    trials = expand(load_sweep(sweep))
    results: dict[str, Any] = {}
    with make_executor(executor, workers, ray_address) as ex:
        for key, result in ex.run(_record_payload, [(t.trial_id, t.scenario) for t in trials]):
            if isinstance(result, WorkerLost) or "error" in result:
                why = result.message if isinstance(result, WorkerLost) else result["error"]
                raise OutputError(f"trial {key} failed, nothing written: {why}")
            results[key] = result
            if on_trial is not None:
                on_trial(len(results))
    partial = out.with_name(out.name + ".partial")
    try:
        with h5py.File(partial, "w") as f:
            f.attrs.update({"format": FORMAT, "version": VERSION, "dt": 1.0 / C.TRACKING_HZ,
                            "low_labels": list(LOW_LABELS), "high_labels": list(HIGH_LABELS),
                            "keypoint_names": list(C.HUMAN_KEYPOINTS), "hit_sim_version": __version__})
            group = f.create_group("trials")
            width = len(str(max(len(trials) - 1, 0)))
            for t in trials:
                rec = results[t.trial_id]
                g = group.create_group(str(t.index).zfill(width))
                g.attrs.update({"trial_id": t.trial_id, **rec["attrs"]})
                for name, arr in rec["arrays"].items():
                    g.create_dataset(name, data=arr, compression="gzip" if arr.size > 64 else None)
        os.replace(partial, out)
    except BaseException:
        partial.unlink(missing_ok=True)
        raise
    return len(trials)


def load(path: str | Path, split: str | None = None) -> list[dict[str, Any]]:
    """The recordings of ``path`` (of ``split`` only, if given): per trial a dict of its tick and
    event arrays and its attributes (``subject``, ``split``, ...), in the sweep's order.

    Raises:
        ConfigError: not a hit_sim recordings file, another format version, or an unknown split.
    """
    import h5py

    if split is not None and split not in SPLITS:
        raise ConfigError(f"split must be one of {', '.join(SPLITS)} or None (got {split!r})")
    if Path(path).is_dir():
        raise ConfigError(f"{path}: a folder (expected a file python -m hit_sim.record wrote)")
    if not Path(path).is_file():
        raise ConfigError(f"{path}: no such file (expected a file python -m hit_sim.record wrote)")
    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        raise ConfigError(f"{path}: not an HDF5 file ({' '.join(str(exc).split())[:200]})") from None
    with f:
        if f.attrs.get("format") != FORMAT:
            raise ConfigError(f"{path}: not a hit_sim recordings file (expected format {FORMAT!r})")
        if int(f.attrs.get("version", -1)) != VERSION:
            raise ConfigError(f"{path}: recordings version {f.attrs.get('version')} (expected {VERSION})")
        out = []
        for name in sorted(f["trials"]):
            g = f["trials"][name]
            attrs = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in g.attrs.items()}
            missing = [k for k in (*TICK_ARRAYS, *EVENT_ARRAYS) if k not in g] + \
                [k for k in TRIAL_ATTRS if k not in attrs]
            if missing:
                raise ConfigError(f"{path}: trials/{name} lacks {missing[0]!r} (expected the layout of "
                                  f"{FORMAT} version {VERSION}, docs/outputs.md)")
            if split is not None and attrs["split"] != split:
                continue
            out.append({**{k: g[k][()] for k in g}, **attrs})
        return out


def splits_of(recordings: Sequence[Mapping[str, Any]]) -> dict[str, set[str]]:
    """The subjects of each split in ``recordings``."""
    out: dict[str, set[str]] = {s: set() for s in SPLITS}
    for r in recordings:
        out[str(r["split"])].add(str(r["subject"]))
    return out


__all__ = ["FORMAT", "SPLITS", "TICK_ARRAYS", "VERSION", "load", "record_sweep", "record_trial", "splits_of",
           "subject_split"]
