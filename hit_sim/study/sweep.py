"""Sweeps: many trials, one row each, and the Table I summary (the command: ``python -m hit_sim.sweep``).

A sweep file::

    name: ablation                 # optional; default the file stem
    base: hit.yaml                 # scenario file (relative to this file) or an inline mapping
    grid:                          # dotted key -> list of values; cartesian product, in file order
      system: [coexistence, cooperation, hit]
      human.subject: [s1, s2, s3, s4, s5]
    list:                          # optional explicit override sets, each combined with every grid point
      - {control.apf_gain: 0.05}
      - {control.apf_gain: 0.10}
    seeds: {start: 0, count: 10}   # or a list [0, 1, 2]; omitted = the base scenario's seed

Trials are expanded in a fixed order (grid points, then list entries, then
seeds) and named ``<values>-seed<N>-<hash>`` where the hash is of the fully
resolved scenario, so an id always means the same trial. Each finished trial
is written atomically to ``trials/<id>.json`` as it arrives; ``--resume``
skips those, so a sweep killed at any moment loses at most the trials in
flight and never repeats one. ``results.csv``, ``summary.md``,
``summary.tex`` and ``summary.png`` are rebuilt from the trial files in trial
order, so they do not depend on the executor or the worker count
(``wall_time_s``, the last column, is the one exception).
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
import os
import re
import sys
import time
import traceback
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from hit_sim.cli import PROG
from hit_sim.errors import ConfigError, OutputError

__all__ = [
    "DEFAULT_RUNNER",
    "SweepSpec",
    "TrialSpec",
    "execute_trial",
    "expand",
    "load_sweep",
    "results_rows",
    "run_sweep",
    "sweep_from_dict",
]

DEFAULT_RUNNER = "hit_sim.trial:run_trial"
SWEEP_KEYS = ("name", "base", "grid", "list", "seeds")
# The most trials one sweep file may expand to (chosen: 10^5 trials of a 30 s scenario are about two
# days on 2 workers here, and expanding them alone takes 40 s and 0.7 GB; a larger study is several
# sweeps).
MAX_TRIALS = 100_000
TRIALS_DIR = "trials"


@dataclasses.dataclass(frozen=True)
class TrialSpec:
    """One expanded trial.

    Attributes:
        index: position in the sweep's trial order.
        trial_id: stable id, ``<values>-seed<N>-<hash of the resolved scenario>``.
        overrides: the swept dotted keys and their values for this trial.
        scenario: the resolved scenario as a plain dict (``scenario_to_dict``).
    """

    index: int
    trial_id: str
    overrides: Mapping[str, Any]
    scenario: Mapping[str, Any]


@dataclasses.dataclass(frozen=True)
class SweepSpec:
    """A validated sweep file.

    Attributes:
        name: sweep name (output folder prefix).
        source: the file it came from, for messages.
        base: the base scenario as a plain dict.
        grid: dotted key → values, cartesian product in this order.
        overrides_list: explicit override sets, each combined with every grid point.
        seeds: seeds to run every combination with; empty = the base seed.
    """

    name: str
    source: str
    base: Mapping[str, Any]
    grid: Mapping[str, tuple[Any, ...]]
    overrides_list: tuple[Mapping[str, Any], ...]
    seeds: tuple[int, ...]

    @property
    def swept_keys(self) -> tuple[str, ...]:
        """Dotted keys that vary, in column order; ``seed`` last."""
        keys = [k for k in self.grid if k != "seed"]
        for entry in self.overrides_list:
            keys += [k for k in entry if k not in keys and k != "seed"]
        return (*keys, "seed")


# --------------------------------------------------------------------------
# Sweep file
# --------------------------------------------------------------------------
def _err(source: str, key: str, what: str, got: Any, expected: str) -> ConfigError:
    from hit_sim.scenario import yaml_flow

    text = repr(got) if isinstance(got, str) else yaml_flow(got)
    if len(text) > 80:
        text = text[:77] + "..."
    return ConfigError(f"{source}: {key}: {what} (got {text}; expected {expected})")


def _seeds(value: Any, source: str) -> tuple[int, ...]:
    def is_int(v: Any) -> bool:
        return isinstance(v, int) and not isinstance(v, bool)

    if isinstance(value, list):
        if not value:
            raise _err(source, "seeds", "empty list", value, "at least one seed")
        for i, v in enumerate(value):
            if not is_int(v) or v < 0:
                raise _err(source, f"seeds[{i}]", "not a seed", v, "an integer >= 0")
        if len(set(value)) != len(value):
            raise _err(source, "seeds", "repeated seed", value, "distinct seeds")
        return tuple(value)
    if isinstance(value, Mapping):
        unknown = sorted(set(value) - {"start", "count"})
        if unknown:
            raise _err(source, f"seeds.{unknown[0]}", "unknown key", unknown[0], "start, count")
        start, count = value.get("start", 0), value.get("count")
        if not is_int(start) or start < 0:
            raise _err(source, "seeds.start", "not a seed", start, "an integer >= 0")
        if not is_int(count) or count < 1:
            raise _err(source, "seeds.count", "not a count", count, "an integer >= 1")
        if count > MAX_TRIALS:
            raise _err(source, "seeds.count", "too many trials", count, f"at most {MAX_TRIALS} trials in one sweep")
        return tuple(range(start, start + count))
    raise _err(source, "seeds", "wrong type", value, "a list of seeds or {start, count}")


def sweep_from_dict(data: Any, source: str = "<dict>", folder: Path = Path(".")) -> SweepSpec:
    """Validate a sweep mapping; ``folder`` resolves a relative ``base`` path.

    Raises:
        ConfigError: one line naming ``source``, the key path and what is allowed.
    """
    import difflib

    from hit_sim.scenario import (
        find_file,
        load_scenario_data,
        relative_or_shipped,
        scenario_from_dict,
        scenario_to_dict,
    )

    if not isinstance(data, Mapping):
        raise _err(source, "(top level)", "wrong type", data, "a mapping with base, grid, list, seeds")
    for key in data:
        if key not in SWEEP_KEYS:
            close = difflib.get_close_matches(str(key), SWEEP_KEYS, n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            if key in ("system", "human", "control", "time_limit", "scene", "perception", "tracking", "seed"):
                if any(k in data for k in ("grid", "list", "seeds")):  # a sweep with a scenario key at its top level
                    hint = "; a scenario key at a sweep's top level: put it under base: (or sweep it in grid:)"
                else:
                    hint = "; this is a scenario file: run it with python -m hit_sim.run, or name it as a sweep's base:"
            raise _err(source, str(key), f"unknown key{hint}", key, "one of " + ", ".join(SWEEP_KEYS))

    base_value = data.get("base")
    if isinstance(base_value, str):
        base_path = find_file(base_value, folder)
        if not base_path.is_file():
            raise _err(source, "base", "file not found", base_value, relative_or_shipped(folder))
        base_raw = load_scenario_data(base_path)
        base_source = str(base_path)
    elif isinstance(base_value, Mapping):
        base_raw = dict(base_value)
        if "base" in base_raw:  # inline mapping inheriting from a file
            from hit_sim.scenario import _merge

            ref = base_raw.pop("base")
            ref_path = find_file(ref, folder) if isinstance(ref, str) else None
            if ref_path is None or not ref_path.is_file():
                raise _err(source, "base.base", "file not found", ref, relative_or_shipped(folder))
            base_raw = _merge(load_scenario_data(ref_path), base_raw)
        base_source = f"{source}: base"
    elif base_value is None:
        raise _err(source, "base", "missing", None, "a scenario file path or an inline scenario mapping")
    else:
        raise _err(source, "base", "wrong type", base_value, "a scenario file path or an inline scenario mapping")
    base = scenario_to_dict(scenario_from_dict(base_raw, base_source))

    grid_raw = data.get("grid") or {}
    if not isinstance(grid_raw, Mapping):
        raise _err(source, "grid", "wrong type", grid_raw, "a mapping of dotted key -> list of values")
    grid: dict[str, tuple[Any, ...]] = {}
    for key, values in grid_raw.items():
        if not isinstance(values, list) or not values:
            raise _err(source, f"grid.{key}", "not a list of values", values, "a non-empty list")
        grid[str(key)] = tuple(values)

    list_raw = data.get("list") or []
    if not isinstance(list_raw, list) or not all(isinstance(e, Mapping) for e in list_raw):
        raise _err(source, "list", "wrong type", list_raw, "a list of mappings of dotted key -> value")
    for i, entry in enumerate(list_raw):
        both = sorted(set(entry) & set(grid))
        if both:
            raise _err(source, f"list[{i}].{both[0]}", "key also in grid", both[0], "each key in grid or list, not both")

    seeds: tuple[int, ...] = ()
    if "seeds" in data:
        seeds = _seeds(data["seeds"], source)
        if "seed" in grid or any("seed" in e for e in list_raw):
            raise _err(source, "seeds", "seed also swept in grid/list", "seed", "seeds in one place only")

    n_trials = math.prod(len(v) for v in grid.values()) * max(len(list_raw), 1) * max(len(seeds), 1)
    if n_trials > MAX_TRIALS:
        raise _err(source, "grid", "too many trials", f"{n_trials} trials (grid x list x seeds)",
                   f"at most {MAX_TRIALS} trials in one sweep")
    name = data.get("name", Path(source).stem if source != "<dict>" else "sweep")
    if not isinstance(name, str) or not name:
        raise _err(source, "name", "wrong type", name, "a non-empty string")
    return SweepSpec(name, source, base, grid, tuple(dict(e) for e in list_raw), seeds)


def load_sweep(path: str | Path) -> SweepSpec:
    """Read and validate a sweep file (see the module docstring)."""
    from hit_sim.scenario import find_file, load_yaml

    p = find_file(path)
    return sweep_from_dict(load_yaml(p, what="sweep"), str(p), p.parent)


def _slug(value: Any) -> str:
    text = value if isinstance(value, str) else json.dumps(value, separators=(",", ""))
    text = text.rsplit(":", 1)[-1]  # import path -> the name
    return re.sub(r"[^A-Za-z0-9.]+", "_", text).strip("_.")[:24] or "x"


def _scenario_hash(scenario: Mapping[str, Any]) -> str:
    canonical = json.dumps(scenario, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(canonical.encode("utf-8")).hexdigest()[:10]


def expand(spec: SweepSpec) -> list[TrialSpec]:
    """Every trial of the sweep, validated, in the sweep's fixed order.

    Raises:
        ConfigError: an override that does not validate (named by the sweep
            file and the dotted key) or two identical trials.
    """
    from hit_sim.scenario import apply_overrides, scenario_to_dict

    keys = list(spec.grid)
    points = [dict(zip(keys, combo, strict=True)) for combo in itertools.product(*spec.grid.values())]
    entries = list(spec.overrides_list) or [{}]
    seeds: Sequence[int | None] = spec.seeds or (None,)
    trials: list[TrialSpec] = []
    seen: dict[str, int] = {}  # resolved-scenario hash -> trial index
    for point, entry, seed in itertools.product(points, entries, seeds):
        overrides: dict[str, Any] = {**point, **entry}
        if seed is not None:
            overrides["seed"] = seed
        scenario = scenario_to_dict(apply_overrides(spec.base, overrides, source=spec.source))
        overrides["seed"] = scenario["seed"]
        prefix = "-".join(_slug(overrides[k]) for k in spec.swept_keys if k in overrides and k != "seed")
        digest = _scenario_hash(scenario)
        trial_id = f"{prefix + '-' if prefix else ''}seed{scenario['seed']}-{digest}"
        if digest in seen:  # the same resolved scenario, however its values were written (3 and 3.0)
            first = trials[seen[digest]]
            raise ConfigError(
                f"{spec.source}: grid: trials {first.index} and {len(trials)} resolve to the same scenario "
                f"(got {_fmt_overrides(first.overrides)} and {_fmt_overrides(overrides)}; "
                "expected distinct values in grid, list and seeds)"
            )
        seen[digest] = len(trials)
        trials.append(TrialSpec(len(trials), trial_id, overrides, scenario))
    return trials


def _fmt_overrides(overrides: Mapping[str, Any]) -> str:
    return ", ".join(f"{k}={json.dumps(v)}" for k, v in overrides.items())


def sweep_identity(trials: Sequence[TrialSpec], runner: str) -> str:
    """A hash of the sweep's trials (their resolved scenarios, in order) and its runner."""
    text = json.dumps({"runner": runner, "trials": [t.trial_id for t in trials]}, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]


# --------------------------------------------------------------------------
# Running one trial (in a worker process)
# --------------------------------------------------------------------------
def execute_trial(scenario_dict: Mapping[str, Any], runner: str = DEFAULT_RUNNER) -> dict[str, Any]:
    """Run one trial from its plain scenario dict; never raises.

    Args:
        scenario_dict: a resolved scenario (``scenario_to_dict`` output).
        runner: import path of the trial function ``f(scenario, progress=None)
            -> TrialResult`` (default ``hit_sim.trial:run_trial``).

    Returns:
        ``{"metrics": dict | None, "error": str | None, "wall_time_s": float}``;
        an exception becomes ``error`` (``Type: message``), and a trial whose
        metrics say it diverged gets its termination reason as ``error``.
    """
    from hit_sim.registry import import_object
    from hit_sim.scenario import scenario_from_dict
    from hit_sim.study.results import to_jsonable

    t0 = time.perf_counter()
    metrics: dict[str, Any] | None = None
    error: str | None = None
    try:
        run_trial = import_object(runner)
        result = run_trial(scenario_from_dict(scenario_dict, "<sweep trial>"), progress=None)
        metrics = to_jsonable(dict(result.metrics))
        termination = str(metrics.get("termination", "")) if metrics else ""
        if "diverg" in termination.lower():
            error = termination
    except Exception as exc:  # one trial's failure must not stop the sweep
        error = f"{type(exc).__name__}: {' '.join(str(exc).split())}"
        frames = traceback.extract_tb(exc.__traceback__)
        if frames:
            error += f" [at {Path(frames[-1].filename).name}:{frames[-1].lineno}]"
    return {"metrics": metrics, "error": error, "wall_time_s": round(time.perf_counter() - t0, 3)}


def _execute_payload(payload: tuple[Mapping[str, Any], str]) -> dict[str, Any]:
    return execute_trial(*payload)


# --------------------------------------------------------------------------
# Output
# --------------------------------------------------------------------------
def _trial_path(out: Path, trial_id: str) -> Path:
    return out / TRIALS_DIR / f"{trial_id}.json"


# The most a trial's record or a sweep's sweep.json is read of (chosen: a record holds a trial's
# metrics and scenario, about 10 kB; sweep.json lists every trial's overrides, about 30 MB for the
# 200,000 trials a sweep expands in seconds). A larger file is not one a sweep wrote.
MAX_RECORD_BYTES = 2**20
MAX_SWEEP_JSON_BYTES = 256 * 2**20


def _read_json(path: Path, limit: int) -> Any:
    """The JSON in ``path``, read no further than ``limit`` bytes; None if it is not there, too large,
    or not JSON."""
    from hit_sim.scenario import read_limited

    try:
        return json.loads(read_limited(path, limit, "a file a sweep wrote").decode("utf-8"))
    except (OSError, ValueError, ConfigError):  # (UnicodeDecodeError is a ValueError)
        return None


def _read_record(path: Path) -> dict[str, Any] | None:
    record = _read_json(path, MAX_RECORD_BYTES)
    return record if isinstance(record, dict) and "trial_id" in record else None


# A clean trial's metrics hold at least these (the fields every runner reports).
REQUIRED_METRICS = ("system", "seed", "completed", "completion_time", "failures", "termination")
# The metrics the reports compute with: a finite number where present (or null where the system has
# no such quantity).
NUMERIC_METRICS = ("completion_time", "automated_path", "guided_path", "human_force", "human_energy", "failures",
                   "push_attempts", "failed_pushes", "adjustments", "tracking_accuracy_low", "tracking_accuracy_high",
                   "majority_share_low", "majority_share_high", "tracking_delay_low", "tracking_delay_high")


def _metric_problem(metrics: Mapping[str, Any]) -> str | None:
    """Why a record's metrics cannot be computed with (a metric of :data:`NUMERIC_METRICS` that is
    not a finite number or null, one that is not a JSON value a trial writes), or None."""
    for key, value in metrics.items():
        if key in NUMERIC_METRICS and value is not None and (
                isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value)
                or value < 0):
            return f"metric {key} is {value!r}, not a finite number >= 0"
        if isinstance(value, Mapping):
            return f"metric {key} is a JSON object"
    return None


def _metrics_of(metrics: Mapping[str, Any], trial: TrialSpec) -> str | None:
    """Why a clean record's metrics are not of ``trial`` (its system, subject and seed; the required
    numbers present), or None."""
    sc = trial.scenario
    for key, want in (("system", sc.get("system")), ("subject", (sc.get("human") or {}).get("subject")),
                      ("seed", sc.get("seed"))):
        if key in metrics and metrics[key] != want:
            return f"metrics are of {key} {metrics[key]!r}, not {want!r}"
    for key in ("completion_time", "failures"):
        if metrics.get(key) is None:
            return f"metric {key} is null"
    if not isinstance(metrics.get("completed"), bool) or not isinstance(metrics.get("termination"), str):
        return "metrics' completed or termination is not what a trial writes"
    return None


def record_digest(record: Mapping[str, Any]) -> str:
    """The SHA-256 of a record's JSON content without its ``digest`` (keys sorted), as the sweep
    stores it in the record: a record whose content no longer matches it was changed or damaged.

    Raises:
        ValueError: the record holds what JSON cannot (NaN, infinity).
    """
    body = {k: v for k, v in record.items() if k != "digest"}
    text = json.dumps(body, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def record_problem(record: Any, trial: TrialSpec) -> str | None:
    """Why ``record`` is not a finished record of ``trial``, or None if it is.

    A record is reused only if its ``digest`` matches its content (:func:`record_digest`), it is
    a mapping naming this trial, holding this trial's resolved scenario and overrides, a
    ``wall_time_s`` number or null, and either an ``error`` string, or no error and metrics with
    :data:`REQUIRED_METRICS` (``seed`` equal to the scenario's) whose numbers are finite numbers.
    """
    if not isinstance(record, Mapping):
        return "not a JSON object"
    try:
        if record.get("digest") != record_digest(record):
            return "its digest does not match its content" if "digest" in record else "it has no digest"
    except (TypeError, ValueError):
        return "it holds what JSON cannot"
    if record.get("trial_id") != trial.trial_id:
        return f"trial_id is {record.get('trial_id')!r}, not {trial.trial_id!r}"
    error, metrics, wall = record.get("error"), record.get("metrics"), record.get("wall_time_s", "missing")
    if error is not None and (not isinstance(error, str) or not error):
        return "error is not a message"
    if metrics is None and not error:
        return "neither metrics nor an error"
    if metrics is not None and not isinstance(metrics, Mapping):
        return "metrics is not a JSON object"
    if metrics is not None and not error:
        missing = [k for k in REQUIRED_METRICS if k not in metrics]
        if missing:
            return f"metrics lack {', '.join(missing)}"
    if metrics is not None and not error and (problem := _metrics_of(metrics, trial)) is not None:
        return problem
    if metrics is not None and (problem := _metric_problem(metrics)) is not None:
        return problem
    if record.get("overrides") != json.loads(json.dumps(dict(trial.overrides))):
        return "its overrides are not this trial's"
    if wall is not None and (isinstance(wall, bool) or not isinstance(wall, (int, float))):
        return "wall_time_s is not a number"
    if record.get("scenario") != trial.scenario:
        return "its scenario is not this trial's"
    return None


def _finished(out: Path, trial: TrialSpec) -> dict[str, Any] | None:
    """The trial's record if it is a valid finished one (see :func:`record_problem`)."""
    path = _trial_path(out, trial.trial_id)
    if not path.exists():
        return None
    record = _read_record(path)
    return record if record is not None and record_problem(record, trial) is None else None


def results_rows(trials: Sequence[TrialSpec], out: Path) -> tuple[list[str], list[dict[str, Any]]]:
    """Columns and rows of ``results.csv`` from the trial files, in trial order.

    Columns: ``trial_id``, the swept keys (``seed`` last), every metric (in the
    order of ``hit_sim.study.results.METRIC_ORDER``, then extras sorted), ``error``,
    ``wall_time_s``. A trial without a valid record (:func:`record_problem`) is left out.
    """
    from hit_sim.study.results import METRIC_ORDER

    records = [r for t in trials if (r := _finished(out, t)) is not None]
    swept: list[str] = []
    for t in trials:
        swept += [k for k in t.overrides if k not in swept and k != "seed"]
    swept.append("seed")
    extra = sorted({k for r in records for k in (r.get("metrics") or {}) if k not in METRIC_ORDER})
    metric_cols = [k for k in (*METRIC_ORDER, *extra) if k not in swept]
    columns = ["trial_id", *swept, *metric_cols, "error", "wall_time_s"]
    rows: list[dict[str, Any]] = []
    for r in records:
        scenario = r.get("scenario") or {}
        row: dict[str, Any] = {"trial_id": r["trial_id"]}
        row.update(r.get("overrides") or {})
        row.update({k: v for k, v in (r.get("metrics") or {}).items() if k not in swept})
        # Error rows still say what ran.
        row.setdefault("system", scenario.get("system"))
        row.setdefault("subject", (scenario.get("human") or {}).get("subject"))
        row["seed"] = scenario.get("seed", row.get("seed"))
        row["error"] = r.get("error")
        row["wall_time_s"] = r.get("wall_time_s")
        rows.append(row)
    return columns, rows


def write_reports(spec: SweepSpec, trials: Sequence[TrialSpec], out: Path) -> list[dict[str, Any]]:
    """Rebuild results.csv, summary.md, summary.tex and summary.png from the trial files."""
    from hit_sim.study.results import (
        atomic_write_text,
        study_markdown,
        summarize,
        summary_latex,
        write_csv,
    )

    columns, rows = results_rows(trials, out)
    write_csv(out / "results.csv", columns, rows)
    summary = summarize(rows)
    # summary.md: one block of statistics per setting of the keys swept besides the study's own
    # (system, subject, seed), so that the systems pair within a setting.
    settings = [k for k in spec.swept_keys if k not in ("system", "human.subject", "seed")]
    atomic_write_text(out / "summary.md", study_markdown(rows, title=f"Sweep {spec.name}", setting_keys=settings))
    atomic_write_text(out / "summary.tex", summary_latex(summary))
    try:
        from hit_sim.study.figures import write_sweep_figure
    except ImportError as exc:
        print(f"{PROG}: warning: summary figure skipped (hit_sim.study.figures unavailable: {exc})", file=sys.stderr)
    else:
        try:
            write_sweep_figure(rows, out / "summary.png")
        except Exception as exc:  # the tables are written; a plotting bug must not lose them
            print(f"{PROG}: warning: summary figure failed: {type(exc).__name__}: {exc}", file=sys.stderr)
    return rows


def _holds_anything(out: Path) -> bool:
    """Whether the folder ``out`` holds anything besides a sweep's lock."""
    from hit_sim.study.results import SWEEP_LOCK

    return out.is_dir() and any(p.name != SWEEP_LOCK for p in out.iterdir())


def _check_out(out: Path, resume: bool, *, locked: bool = False) -> Path:
    """``out`` resolved (a symbolic link to its folder), checked writable, not another live sweep's
    (unless this process holds its lock: ``locked``) and, unless ``resume``, empty."""
    from hit_sim.study.results import SWEEP_LOCK, check_out_path, lock_sweep_folder

    out = check_out_path(out)
    if not locked and (out / SWEEP_LOCK).exists():  # another live sweep writes here: say so, not merely "not empty"
        os.close(lock_sweep_folder(out))
    if not resume and _holds_anything(out):
        raise ConfigError(
            f"--out: folder exists and is not empty (got {out}; expected a new folder, or --resume to continue it)"
        )
    return out


def _check_resumable(out: Path, spec: SweepSpec, identity: str, trial_ids: list[str], runner: str) -> None:
    """A folder to resume must be empty or this sweep's own (its sweep.json has the same identity)."""
    if not _holds_anything(out):
        return
    meta = _read_json(out / "sweep.json", MAX_SWEEP_JSON_BYTES)
    if not isinstance(meta, dict):
        raise ConfigError(f"--resume: not a sweep folder (got {out} without a readable sweep.json; "
                          "expected a folder written by python -m hit_sim.sweep)")
    same = meta.get("identity") == identity
    if "identity" not in meta:  # written before sweeps recorded their identity: compare the trials
        ids = [t.get("trial_id") for t in meta.get("trials") or [] if isinstance(t, dict)]
        same = meta.get("runner") == runner and ids == trial_ids
    if not same and (meta.get("source"), meta.get("name"), meta.get("runner")) == (spec.source, spec.name, runner):
        raise ConfigError(f"--resume: {out} was written by {spec.source} as it was then (got trials that resolve "
                          f"to other scenarios; expected this sweep's {len(trial_ids)} trials: a file it reads, "
                          "the sweep or a base: scenario, was edited since; run it into a new folder)")
    if not same:
        theirs = f"{len(meta.get('trials') or [])} trials of sweep {meta.get('name')!r} from {meta.get('source')}"
        raise ConfigError(f"--resume: {out} belongs to another sweep (got {theirs}; expected this sweep's "
                          f"{len(trial_ids)} trials of {spec.name!r} from {spec.source}, same runner)")


def run_sweep(
    spec: SweepSpec,
    out: str | Path,
    *,
    workers: int | None = None,
    executor: str = "process",
    ray_address: str | None = None,
    resume: bool = False,
    runner: str = DEFAULT_RUNNER,
    on_trial: Callable[[TrialSpec, dict[str, Any]], None] | None = None,
) -> list[dict[str, Any]]:
    """Run every trial of ``spec`` not yet in ``out/trials`` and write the reports.

    Args:
        spec: validated sweep.
        out: output folder; must be new or empty unless ``resume``.
        workers: process pool size (None = all CPUs; 0 = in this process), or
            the most Ray tasks in flight.
        executor: ``process`` or ``ray``.
        ray_address: existing Ray cluster; None starts a local instance.
        resume: keep finished trials found in ``out/trials`` and run the rest.
        runner: trial function import path, see :func:`execute_trial`.
        on_trial: called in this process after each trial file is written.

    Returns:
        The results rows, in trial order.
    """
    from hit_sim.plugins import check_plugins
    from hit_sim.scenario import scenario_from_dict
    from hit_sim.study.executors import check_executor
    from hit_sim.study.results import lock_sweep_folder

    out = _check_out(Path(out), resume)
    trials = expand(spec)
    check_executor(executor, workers, ray_address)
    if executor == "process" and workers != 0:
        from hit_sim.study.executors.process import check_preload

        check_preload()  # before anything is written
    identity = sweep_identity(trials, runner)
    if resume:
        _check_resumable(out, spec, identity, [t.trial_id for t in trials], runner)
    checked: set[tuple[str, str, str]] = set()
    for t in trials:  # plug-ins named by import path: their interfaces, once each, before any trial
        sc = t.scenario
        names = (sc["system"], sc["tracking"]["low"]["kind"], sc["human"]["subject"])
        if any(":" in n for n in names) and names not in checked:
            checked.add(names)
            check_plugins(scenario_from_dict(sc, spec.source))
    # One sweep writer per folder: the lock, then the checks again (a sweep that finished between
    # the first checks and the lock has filled the folder).
    lock = lock_sweep_folder(out)
    try:
        _check_out(out, resume, locked=True)
        if resume:
            _check_resumable(out, spec, identity, [t.trial_id for t in trials], runner)
        return _run_locked(spec, trials, out, identity, workers, executor, ray_address, runner, on_trial)
    finally:
        os.close(lock)


def _run_locked(spec: SweepSpec, trials: list[TrialSpec], out: Path, identity: str, workers: int | None,
                executor: str, ray_address: str | None, runner: str,
                on_trial: Callable[[TrialSpec, dict[str, Any]], None] | None) -> list[dict[str, Any]]:
    """:func:`run_sweep`'s work, with the folder's lock held."""
    from hit_sim.study.executors import WorkerLost, make_executor
    from hit_sim.study.results import atomic_write_json, to_jsonable

    (out / TRIALS_DIR).mkdir(parents=True, exist_ok=True)
    for stray in (out / TRIALS_DIR).glob(".*.json.*.tmp"):  # a write cut short by a kill
        stray.unlink(missing_ok=True)
    atomic_write_json(out / "sweep.json", {
        "name": spec.name, "source": spec.source, "runner": runner, "identity": identity,
        "trials": [{"trial_id": t.trial_id, "overrides": dict(t.overrides)} for t in trials],
    })
    pending = []
    for t in trials:
        path = _trial_path(out, t.trial_id)
        if path.is_dir() or (path.exists() and not path.is_file()):
            raise OutputError(f"--out: {path} is not a file (expected a trial's record, or nothing, there)")
        if path.exists():
            problem = record_problem(_read_record(path) or "unreadable", t)
            if problem is None:
                continue
            print(f"{PROG}: warning: {path} is not a finished record of this trial ({problem}); running it again",
                  file=sys.stderr)
        pending.append(t)
    if pending:
        by_id = {t.trial_id: t for t in pending}
        tasks = [(t.trial_id, (t.scenario, runner)) for t in pending]
        # By module path, so that workers import it even when this file runs as __main__.
        from hit_sim.study.sweep import _execute_payload as fn

        with make_executor(executor, workers, ray_address) as pool:
            for trial_id, outcome in pool.run(fn, tasks):
                trial = by_id[trial_id]
                if isinstance(outcome, WorkerLost):  # the trial took its worker down: its error row
                    outcome = {"metrics": None, "error": f"WorkerLost: {outcome.message}", "wall_time_s": None}
                record = to_jsonable({"trial_id": trial_id, "index": trial.index, "overrides": dict(trial.overrides),
                                      **outcome, "scenario": trial.scenario})
                record["digest"] = record_digest(record)
                atomic_write_json(_trial_path(out, trial_id), record)
                if on_trial is not None:
                    on_trial(trial, record)
    return write_reports(spec, trials, out)
