"""Writing results without half-written files, and the sweep tables.

Every file goes to a temporary name in the same folder first and is renamed
over the target (``os.replace`` is atomic on POSIX), so a killed process leaves
either the old file, the new file, or a stray ``.tmp`` that readers ignore.
A whole trial folder is staged the same way (:func:`staged_dir`).

The sweep tables: ``results.csv`` (one row per trial, every metric) and the
study summary: the Table I layout (rows = systems; mean ± std of completion
time, automated path, guided path, human force, human energy, failures), the
95 % t-intervals of those means, the paired differences between systems (trials
pair by subject and seed, which give the same person and draws to every system,
see :func:`hit_sim.world.trial_seed_sequence`) with paired t-intervals, and the
trackers' accuracy beside its majority-class baseline and their delay.
"""

from __future__ import annotations

import contextlib
import csv
import fcntl
import hashlib
import io
import json
import math
import os
import shutil
import tempfile
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from hit_sim.errors import OutputError

__all__ = [
    "DIFFERENCE_METRICS",
    "METRIC_ORDER",
    "PAIRED_COMPARISONS",
    "PAIR_KEYS",
    "STUDY_METRICS",
    "SUMMARY_METRICS",
    "EXTRA_SYSTEM_LABELS",
    "SYSTEM_LABELS",
    "MetricStats",
    "PairedDifference",
    "StagedFolder",
    "SystemSummary",
    "atomic_write_bytes",
    "atomic_write_json",
    "atomic_write_text",
    "check_out_path",
    "format_csv_value",
    "group_rows",
    "mean_std",
    "metric_value",
    "paired_differences",
    "staged_dir",
    "study_markdown",
    "summarize",
    "summary_latex",
    "summary_markdown",
    "system_label",
    "t_quantile",
    "to_jsonable",
    "write_csv",
    "write_trace_npz",
]

# metrics.json keys in a fixed order (results.csv's metric columns); unknown extra keys follow, sorted.
METRIC_ORDER: tuple[str, ...] = (
    "system", "subject", "seed", "task_sequence", "completed", "completion_time",
    "automated_path", "guided_path", "human_force", "human_energy", "failures",
    "push_attempts", "failed_pushes", "adjustments", "tracking_accuracy_low",
    "tracking_accuracy_high", "majority_share_low", "majority_share_high", "tracking_delay_low",
    "tracking_missed_low", "tracking_delay_high", "tracking_missed_high", "min_separation",
    "unintended_contacts", "max_part_force", "max_human_contact_force", "max_human_contact_share", "ssm_violation_time", "ssm_stops",
    "automated_tcp_speed", "termination",
)

# (metric key, column title, decimals) in the layout of the paper's Table I.
SUMMARY_METRICS: tuple[tuple[str, str, int], ...] = (
    ("completion_time", "Completion Time (s)", 1),
    ("automated_path", "Automated Path (m)", 2),
    ("guided_path", "Guided Path (m)", 2),
    ("human_force", "Human Force (N)", 2),
    ("human_energy", "Human Energy (J)", 2),
    ("failures", "Number of Failures", 1),
)

SYSTEM_LABELS: dict[str, str] = {
    "coexistence": "Coexistence Mode",
    "cooperation": "Cooperation Mode",
    "hit": "HIT System",
}
# Systems beyond the paper's three (speed and separation monitoring, docs/ssm.md): listed after them,
# under these labels.
EXTRA_SYSTEM_LABELS: dict[str, str] = {
    "coexistence_ssm": "Coexistence + SSM",
    "hit_ssm": "HIT + SSM",
}


def system_label(system: str) -> str:
    """A system's label in the summaries (its name where it has none)."""
    return SYSTEM_LABELS.get(system) or EXTRA_SYSTEM_LABELS.get(system, system)


# --------------------------------------------------------------------------
# Atomic files
# --------------------------------------------------------------------------
def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` via a temporary file in the same folder and a rename."""
    target = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        os.fchmod(fd, 0o666 & ~_umask())  # mkstemp makes 0600; give the usual permissions
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def atomic_write_text(path: str | Path, text: str) -> None:
    """Atomically write UTF-8 ``text`` to ``path``."""
    atomic_write_bytes(path, text.encode("utf-8"))


def to_jsonable(value: Any) -> Any:
    """Plain JSON types: numpy scalars/arrays → Python, tuples → lists, NaN/inf → None."""
    if isinstance(value, Mapping):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return to_jsonable(value.tolist())
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, Path):
        return str(value)
    return value


def atomic_write_json(path: str | Path, obj: Any) -> None:
    """Atomically write ``obj`` (made JSON-safe by :func:`to_jsonable`) as indented JSON."""
    text = json.dumps(to_jsonable(obj), indent=2, allow_nan=False) + "\n"
    atomic_write_text(path, text)


def write_trace_npz(path: str | Path, trace: Mapping[str, Any]) -> None:
    """Atomically write the trace arrays as a compressed ``.npz``."""
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **{k: np.asarray(v) for k, v in trace.items()})
    atomic_write_bytes(path, buffer.getvalue())


def check_out_path(out: str | Path, what: str = "--out") -> Path:
    """Check, before any work, that a folder ``out`` can be created or replaced here.

    Walks up to the first existing ancestor: it must be a folder (not a file) that
    this process may write into, and every new name on the way, the staging name
    included, must fit the file system's name length. Nothing is created.

    A symbolic link at ``out`` is resolved: the folder it names is the one checked, written and
    replaced (the link stays and names the results); a link to nothing is refused.

    Returns:
        ``out`` made absolute (resolved where it is a link).

    Raises:
        OutputError: one line naming ``what``, the path and what is wrong.
    """
    final = Path(os.path.abspath(out))
    if _is_link(final):
        target = Path(os.path.realpath(final))
        if not _exists(target):
            raise OutputError(f"{what}: {final} is a symbolic link to {target}, which does not exist "
                              f"(expected a folder, or a link to an existing one)")
        final = target
    ancestor = final.parent
    new_names = [final.name]
    while not _exists(ancestor):
        new_names.append(ancestor.name)
        ancestor = ancestor.parent
    name_max = _name_max(ancestor if ancestor.is_dir() else ancestor.parent)
    for name in new_names:
        if len(os.fsencode(name)) > name_max:
            raise OutputError(f"{what}: folder name too long (got {len(os.fsencode(name))} bytes, {name[:40]}...; "
                              f"expected at most {name_max} bytes per name here)")
    if final.exists() and not final.is_dir():
        raise OutputError(f"{what}: not a folder (got {final}; expected a new folder or a previous one's)")
    if not ancestor.is_dir():
        raise OutputError(f"{what}: {ancestor} is a file, not a folder (got {final}; expected a path under a folder)")
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise OutputError(f"{what}: cannot write into {ancestor} (got {final}; expected a folder you may write to)")
    return final


def _is_link(path: Path) -> bool:
    try:
        return path.is_symlink()
    except OSError:  # a name too long: not a link (the name check below says what is wrong)
        return False


def _exists(path: Path) -> bool:
    try:
        os.stat(path)
    except FileNotFoundError:
        return False
    except OSError:  # a name too long, a file where a folder should be: not there as a folder
        return False
    return True


def _name_max(folder: Path) -> int:
    try:
        return int(os.pathconf(folder, "PC_NAME_MAX"))
    except (OSError, ValueError):
        return 255


# The lock file a sweep holds in its folder while it writes there (hidden; it stays when the sweep ends).
SWEEP_LOCK = ".hit_sim-sweep.lock"


def lock_sweep_folder(folder: Path, what: str = "--out") -> int:
    """Create ``folder`` (and its parents) and take its sweep lock; returns the lock's descriptor,
    held until it is closed or the process ends (the lock dies with it, even on SIGKILL).

    Raises:
        OutputError: another live process holds the lock (one sweep writer per folder), or the
            folder cannot be created.
    """
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd = os.open(folder / SWEEP_LOCK, os.O_RDWR | os.O_CREAT, 0o666)
    except OSError as exc:
        raise OutputError(f"{what}: cannot create {folder} ({exc.strerror or exc}; expected a folder that can be created "
                          "there)") from None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(fd)
        raise OutputError(f"{what}: another hit_sim sweep is writing {folder} (got its lock {SWEEP_LOCK}; "
                          f"expected one sweep writer per folder)") from None
    return fd


def _staging_name(final: Path) -> str:
    """A hidden name beside ``final``, the same for every writer of ``final``, short enough for any name."""
    digest = hashlib.sha256(os.fsencode(final.name)).hexdigest()[:10]
    return f".{final.name[:60]}.{digest}.hit_sim-tmp"


class StagedFolder:
    """A folder written beside its target under a hidden name, then renamed over it.

    ``open()`` (before the work) creates the parents and the staging folder and locks
    it, so an unwritable place fails before anything runs, and a second writer of the
    same target is refused while the first is alive (the lock dies with its process,
    even on SIGKILL; a dead writer's staging folder is cleared by the next one).
    ``commit()`` renames the staging folder into place; ``abort()`` removes it and the
    parents ``open()`` created.

    Args:
        target: the folder to write.
        may_replace: given an existing ``target``, whether it may be replaced
            (re-checked at ``commit()``: something may have appeared meanwhile).
        what: names the target in messages (``--out``).
    """

    def __init__(self, target: str | Path, may_replace: Callable[[Path], bool] = lambda p: False,
                 what: str = "--out") -> None:
        self.final = check_out_path(target, what)
        self.may_replace = may_replace
        self.what = what
        self.path = self.final.parent / _staging_name(self.final)
        self._fd: int | None = None
        self._made: list[Path] = []

    def open(self) -> Path:
        """Create and lock the staging folder; returns it.

        Raises:
            OutputError: the place is not writable, or another live process writes the same target.
        """
        missing: list[Path] = []
        parent = self.final.parent
        while not parent.exists():
            missing.append(parent)
            parent = parent.parent
        try:
            for folder in reversed(missing):
                folder.mkdir()
                self._made.append(folder)
            self._take()
        except OSError as exc:
            self._remove_made()
            raise OutputError(f"{self.what}: cannot create {self.final} ({exc.strerror or exc}; expected a folder "
                              "that can be created there)") from None
        os.chmod(self.path, 0o777 & ~_umask())
        return self.path

    def _take(self) -> None:
        for _ in range(2):
            try:
                os.mkdir(self.path)
            except FileExistsError:
                fd = os.open(self.path, os.O_RDONLY)
                try:
                    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                except BlockingIOError:
                    os.close(fd)
                    raise OutputError(
                        f"{self.what}: another hit_sim process is writing {self.final} "
                        f"(got its staging folder {self.path.name}; expected one writer per folder)") from None
                os.close(fd)
                shutil.rmtree(self.path, ignore_errors=True)  # left by a writer that died
                continue
            self._fd = os.open(self.path, os.O_RDONLY)
            fcntl.flock(self._fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            return
        raise OutputError(f"{self.what}: cannot take the staging folder {self.path}")

    def commit(self) -> Path:
        """Rename the staging folder to the target (replacing a replaceable one); returns the target.

        Raises:
            OutputError: the target cannot be replaced or the rename fails; the
                staging folder then stays, with everything written into it, and the
                message says where.
        """
        old: Path | None = None
        try:
            if self.final.exists() or self.final.is_symlink():
                if not self.final.is_dir() or self.final.is_symlink() or not self.may_replace(self.final):
                    raise OutputError(
                        f"{self.what}: {self.final} appeared meanwhile and is not one of ours, so it is left "
                        f"alone; the results are in {self.path}")
                old = self.final.parent / f"{self.path.name}.old"
                shutil.rmtree(old, ignore_errors=True)
                os.replace(self.final, old)
            os.replace(self.path, self.final)
        except OSError as exc:
            raise OutputError(f"{self.what}: cannot move the results into {self.final} ({exc.strerror or exc}); "
                              f"they are in {self.path}") from None
        finally:
            self._unlock()
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
        self._made = []
        return self.final

    def abort(self) -> None:
        """Remove the staging folder and any parents ``open()`` created (idempotent)."""
        shutil.rmtree(self.path, ignore_errors=True)
        self._unlock()
        self._remove_made()

    def _unlock(self) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None

    def _remove_made(self) -> None:
        for folder in reversed(self._made):
            with contextlib.suppress(OSError):
                folder.rmdir()
        self._made = []


@contextlib.contextmanager
def staged_dir(target: str | Path, may_replace: Callable[[Path], bool] = lambda p: True) -> Iterator[Path]:
    """Yield a fresh staging folder for ``target``; on success it becomes ``target``.

    On an exception (``KeyboardInterrupt`` included) the staging folder is removed and
    ``target`` is left as it was. An existing ``target`` is replaced where
    ``may_replace(target)`` (the caller decides what may be).
    """
    staged = StagedFolder(target, may_replace)
    tmp = staged.open()
    try:
        yield tmp
    except BaseException:
        staged.abort()
        raise
    staged.commit()


# --------------------------------------------------------------------------
# CSV
# --------------------------------------------------------------------------
def format_csv_value(value: Any) -> str:
    """A cell: empty for None, ``repr`` precision for floats, JSON for lists/mappings."""
    value = to_jsonable(value)
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (list, dict)):
        return json.dumps(value, separators=(",", ":"))
    return str(value)


def write_csv(path: str | Path, columns: Sequence[str], rows: Sequence[Mapping[str, Any]]) -> None:
    """Atomically write ``rows`` (missing keys → empty cells) under ``columns``."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(columns)
    for row in rows:
        writer.writerow([format_csv_value(row.get(c)) for c in columns])
    atomic_write_text(path, buffer.getvalue())


# --------------------------------------------------------------------------
# Table I summary
# --------------------------------------------------------------------------
@dataclass(frozen=True)
class MetricStats:
    """Mean, sample standard deviation (ddof = 1; 0 for a single value) and 95 % interval over ``n`` trials.

    ``half_width`` is the half width of the 95 % confidence interval of the mean from Student's
    t (``t(0.975, n - 1) * std / sqrt(n)``), None for a single value.
    """

    mean: float
    std: float
    n: int
    half_width: float | None = None

    @property
    def interval(self) -> tuple[float, float] | None:
        """The 95 % confidence interval of the mean, (low, high); None for a single value."""
        if self.half_width is None:
            return None
        return self.mean - self.half_width, self.mean + self.half_width


@dataclass(frozen=True)
class SystemSummary:
    """One row of the Table I summary.

    Attributes:
        system: system name as in the scenario (``hit``).
        label: row title (``HIT System``).
        trials: trials of this system in the sweep.
        errors: of those, trials that raised or diverged (left out of the statistics).
        stats: per summary metric, the statistics, or None where every value is null.
        terminations: how the clean trials ended (``completed``, ``gave_up``, ...) and how many.
    """

    system: str
    label: str
    trials: int
    errors: int
    stats: Mapping[str, MetricStats | None]
    terminations: Mapping[str, int] = field(default_factory=dict)


def t_quantile(dof: int, level: float = 0.95) -> float:
    """The two-sided Student's t quantile ``t((1 + level) / 2, dof)`` (e.g. 2.262 for dof 9)."""
    from scipy.stats import t as student_t

    if dof < 1:
        raise ValueError(f"t_quantile needs dof >= 1, got {dof}")
    return float(student_t.ppf(0.5 + level / 2.0, dof))


def mean_std(values: Sequence[float]) -> MetricStats:
    """Mean, sample std (ddof = 1, 0.0 for one value) and 95 % t-interval of a non-empty sequence."""
    if not values:
        raise ValueError(f"mean_std needs at least one value, got {values!r}")
    arr = np.asarray(values, dtype=float)
    if arr.size == 1:
        return MetricStats(mean=float(arr[0]), std=0.0, n=1)
    std = float(arr.std(ddof=1))
    half = t_quantile(arr.size - 1) * std / math.sqrt(arr.size)
    return MetricStats(mean=float(arr.mean()), std=std, n=int(arr.size), half_width=half)


# Further per-trial metrics the summary reports beside Table I's (metric key, title, decimals).
STUDY_METRICS: tuple[tuple[str, str, int], ...] = (
    ("adjustments", "Adjustments", 1),
    ("tracking_accuracy_low", "Accuracy low", 3),
    ("majority_share_low", "Majority baseline low", 3),
    ("tracking_gain_low", "Accuracy − baseline low", 3),
    ("tracking_delay_low", "Delay low (s)", 2),
    ("tracking_missed_low", "Missed changes low", 1),
    ("tracking_accuracy_high", "Accuracy high", 3),
    ("majority_share_high", "Majority baseline high", 3),
    ("tracking_gain_high", "Accuracy − baseline high", 3),
    ("tracking_delay_high", "Delay high (s)", 2),
    ("tracking_missed_high", "Missed changes high", 1),
    ("min_separation", "Min separation (m)", 3),
    ("ssm_violation_time", "S_p violation (s)", 2),
    ("ssm_stops", "SSM stops", 1),
    ("automated_tcp_speed", "Automated TCP speed (m/s)", 3),
)

# The paired comparisons of the study: (system, baseline); each difference is system − baseline.
PAIRED_COMPARISONS: tuple[tuple[str, str], ...] = (("hit", "coexistence"), ("hit", "cooperation"),
                                                   # does speed and separation monitoring reach cooperation's time?
                                                   ("coexistence_ssm", "coexistence"), ("hit_ssm", "hit"),
                                                   ("coexistence_ssm", "cooperation"), ("hit_ssm", "cooperation"))
# What pairs two trials of different systems: the same person, task order and draws (README.md,
# "What a trial is"; hit_sim.world.trial_seed_sequence).
PAIR_KEYS: tuple[str, ...] = ("subject", "seed")
# The metrics whose paired differences the summary gives.
DIFFERENCE_METRICS: tuple[tuple[str, str, int], ...] = (*SUMMARY_METRICS, ("adjustments", "Adjustments", 1))


def metric_value(row: Mapping[str, Any], key: str) -> float | None:
    """A row's metric as a float; None where null or empty (a results row or a results.csv row).

    Two derived keys: ``tracking_gain_<level>`` = accuracy − majority baseline, and
    ``total_path`` = automated + guided path (the modes the system has; None where it has neither).
    """
    if key == "total_path":
        parts = [v for k in ("automated_path", "guided_path") if (v := metric_value(row, k)) is not None]
        return sum(parts) if parts else None
    if key.startswith("tracking_gain_"):
        level = key.rsplit("_", 1)[1]
        acc, base = metric_value(row, f"tracking_accuracy_{level}"), metric_value(row, f"majority_share_{level}")
        return None if acc is None or base is None else acc - base
    value = row.get(key)
    if value is None or value == "":
        return None
    if isinstance(value, str):
        value = {"true": 1.0, "false": 0.0}.get(value, value)
    return float(value)


def _clean(row: Mapping[str, Any]) -> bool:
    return not row.get("error")


def summarize(rows: Sequence[Mapping[str, Any]]) -> list[SystemSummary]:
    """Group sweep rows by ``system`` and compute the Table I and study statistics.

    Args:
        rows: one mapping per trial with ``system``, ``error`` (None/empty when
            the trial ran cleanly) and the metric keys (None where null).

    Returns:
        Rows for the paper's systems in the paper's order, then any others in
        order of first appearance. ``stats`` holds every key of
        :data:`SUMMARY_METRICS` and :data:`STUDY_METRICS`.
    """
    order: list[str] = []
    for row in rows:
        system = str(row.get("system"))
        if system not in order:
            order.append(system)
    paper = [s for s in SYSTEM_LABELS if s in order]
    order = paper + [s for s in order if s not in SYSTEM_LABELS]
    out: list[SystemSummary] = []
    for system in order:
        mine = [r for r in rows if str(r.get("system")) == system]
        clean = [r for r in mine if _clean(r)]
        stats: dict[str, MetricStats | None] = {}
        for key, _, _ in (*SUMMARY_METRICS, *STUDY_METRICS):
            values = [v for r in clean if (v := metric_value(r, key)) is not None]
            stats[key] = mean_std(values) if values else None
        ends: dict[str, int] = {}
        for r in clean:
            end = str(r.get("termination") or "unknown")
            ends[end] = ends.get(end, 0) + 1
        out.append(SystemSummary(system, system_label(system), len(mine),
                                 len(mine) - len(clean), stats, ends))
    return out


@dataclass(frozen=True)
class PairedDifference:
    """``system`` − ``baseline`` over the pairs of trials that share (subject, seed).

    Attributes:
        system, baseline: the systems compared (``hit``, ``coexistence``).
        pairs: pairs in which both trials ran cleanly.
        stats: per metric of :data:`DIFFERENCE_METRICS`, the mean, std and 95 % t-interval of
            the per-pair differences (a paired t-interval), or None where either side is null.
    """

    system: str
    baseline: str
    pairs: int
    stats: Mapping[str, MetricStats | None]


def paired_differences(rows: Sequence[Mapping[str, Any]],
                       comparisons: Sequence[tuple[str, str]] = PAIRED_COMPARISONS,
                       pair_keys: Sequence[str] = PAIR_KEYS,
                       metrics: Sequence[str] | None = None) -> list[PairedDifference]:
    """The paired differences between systems (only the comparisons whose systems both ran).

    ``metrics``: the keys to difference (default those of :data:`DIFFERENCE_METRICS`; any key
    :func:`metric_value` knows).

    Two trials pair when they agree on every key of ``pair_keys``; a key that more than one
    trial of a system holds (a sweep that varies something else as well) pairs nothing, so
    group such a sweep first (:func:`group_rows`). Trials with errors are left out.
    """
    def index(system: str) -> dict[tuple[Any, ...], Mapping[str, Any]]:
        seen: dict[tuple[Any, ...], int] = {}
        found: dict[tuple[Any, ...], Mapping[str, Any]] = {}
        for r in rows:
            if str(r.get("system")) != system or not _clean(r):
                continue
            key = tuple(str(r.get(k)) for k in pair_keys)
            seen[key] = seen.get(key, 0) + 1
            found[key] = r
        return {k: r for k, r in found.items() if seen[k] == 1}

    present = {str(r.get("system")) for r in rows}
    out: list[PairedDifference] = []
    for system, baseline in comparisons:
        if system not in present or baseline not in present:
            continue
        a, b = index(system), index(baseline)
        common = [k for k in a if k in b]
        stats: dict[str, MetricStats | None] = {}
        for key in (metrics if metrics is not None else [k for k, _, _ in DIFFERENCE_METRICS]):
            diffs = [va - vb for k in common
                     if (va := metric_value(a[k], key)) is not None and (vb := metric_value(b[k], key)) is not None]
            stats[key] = mean_std(diffs) if diffs else None
        out.append(PairedDifference(system, baseline, len(common), stats))
    return out


def _settingmetric_value(row: Mapping[str, Any], key: str) -> Any:
    value = row.get(key)
    return None if value == "" else value


def group_rows(rows: Sequence[Mapping[str, Any]],
               setting_keys: Sequence[str]) -> list[tuple[str, list[Mapping[str, Any]]]]:
    """Rows grouped by the values of ``setting_keys``, in order of first appearance.

    Each group is named ``key=value, ...`` over the keys a trial sets (``defaults`` where it
    sets none of them); with no setting keys, one group ``all`` holds every row.
    """
    groups: dict[tuple[Any, ...], list[Mapping[str, Any]]] = {}
    names: dict[tuple[Any, ...], str] = {}
    for r in rows:
        values = tuple(_settingmetric_value(r, k) for k in setting_keys)
        key = tuple(json.dumps(v, sort_keys=True) for v in values)
        if key not in groups:
            groups[key] = []
            parts = [f"{k}={v}" for k, v in zip(setting_keys, values, strict=True) if v is not None]
            names[key] = ", ".join(parts) if parts else ("defaults" if setting_keys else "all")
        groups[key].append(r)
    return [(names[k], g) for k, g in groups.items()]


def _cell(stats: MetricStats | None, decimals: int, pm: str) -> str:
    if stats is None:
        return "N/A"
    if stats.n == 1:  # one trial has no spread to report
        return f"{stats.mean:.{decimals}f}"
    return f"{stats.mean:.{decimals}f}{pm}{stats.std:.{decimals}f}"


def _interval_cell(stats: MetricStats | None, decimals: int) -> str:
    """``mean [low, high]`` (the 95 % interval); the mean alone from one value; N/A where null."""
    if stats is None:
        return "N/A"
    interval = stats.interval
    if interval is None:
        return f"{stats.mean:.{decimals}f}"
    lo, hi = interval
    return f"{stats.mean:.{decimals}f} [{lo:.{decimals}f}, {hi:.{decimals}f}]"


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"


def _table(head: Sequence[str], body: Sequence[Sequence[str]]) -> list[str]:
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join(["---"] + [":---:"] * (len(head) - 1)) + "|"]
    lines += ["| " + " | ".join(cells) + " |" for cells in body]
    return lines


def _table_one_lines(summary: Sequence[SystemSummary]) -> list[str]:
    head = ["System", *(t for _, t, _ in SUMMARY_METRICS)]
    body = [[row.label, *(_cell(row.stats[k], d, " ± ") for k, _, d in SUMMARY_METRICS)] for row in summary]
    return _table(head, body)


_ENDS = (("completed", "completed"), ("gave_up", "gave up"), ("time_limit", "at the time limit"))


def _notes(summary: Sequence[SystemSummary]) -> list[str]:
    lines = []
    for row in summary:
        note = f"- {row.label}: {_count(row.trials, 'trial')}"
        if row.errors:
            note += f", {row.errors} with errors (left out)"
        ends = [f"{row.terminations[k]} {words}" for k, words in _ENDS if row.terminations.get(k)]
        if ends:
            note += " (" + ", ".join(ends) + ")"
        lines.append(note)
    return lines


def summary_markdown(summary: Sequence[SystemSummary], title: str = "Sweep summary") -> str:
    """Markdown table in the layout of Table I (mean ± std; N/A where null)."""
    lines = [f"# {title}", "", *_table_one_lines(summary), "", _TABLE_ONE_NOTE, *_notes(summary)]
    return "\n".join(lines) + "\n"


_TABLE_ONE_NOTE = ("Mean ± sample standard deviation over trials (the mean alone from a single trial); "
                   "N/A where the system has no such quantity.")


def _block_lines(rows: Sequence[Mapping[str, Any]], level: str, *, table_one: bool = True) -> list[str]:
    """The study statistics of one group of rows: Table I, intervals, paired differences, tracking."""
    summary = summarize(rows)
    lines = [*_table_one_lines(summary), "", _TABLE_ONE_NOTE, *_notes(summary), ""] if table_one else []
    lines += [f"{level} 95 % confidence intervals of the means", ""]
    head = ["System", *(t for _, t, _ in SUMMARY_METRICS), "Adjustments"]
    body = [[row.label, *(_interval_cell(row.stats[k], d) for k, _, d in SUMMARY_METRICS),
             _interval_cell(row.stats["adjustments"], 1)] for row in summary]
    lines += [*_table(head, body), "",
              "Mean [95 % interval of the mean, Student's t over the trials].", ""]
    differences = paired_differences(rows)
    if differences:
        lines += [f"{level} Paired differences (pairs share subject and seed)", ""]
        head = ["Comparison", "Pairs", *(t for _, t, _ in DIFFERENCE_METRICS)]
        body = [[f"{system_label(d.system)} − {system_label(d.baseline)}",
                 str(d.pairs), *(_interval_cell(d.stats[k], dec) for k, _, dec in DIFFERENCE_METRICS)]
                for d in differences]
        lines += [*_table(head, body), "",
                  "Mean difference [paired 95 % t-interval]; an interval that excludes 0 is a difference "
                  "the pairs resolve. N/A where either system has no such quantity.", ""]
    lines += [f"{level} Intention tracking", ""]
    head = ["System", "Level", "Accuracy", "Majority baseline", "Accuracy − baseline", "Delay (s)",
            "Missed changes"]
    body = []
    for row in summary:
        for tier in ("low", "high"):
            st = row.stats
            body.append([row.label, tier, _cell(st[f"tracking_accuracy_{tier}"], 3, " ± "),
                         _cell(st[f"majority_share_{tier}"], 3, " ± "),
                         _interval_cell(st[f"tracking_gain_{tier}"], 3),
                         _cell(st[f"tracking_delay_{tier}"], 2, " ± "),
                         _cell(st[f"tracking_missed_{tier}"], 1, " ± ")])
    lines += [*_table(head, body), "",
              "Frame-wise accuracy beside the majority-class baseline of the same ticks (the share of "
              "the trial's most frequent ground-truth label: what always answering it scores), mean ± std; "
              "accuracy − baseline per trial, mean [95 % interval]; delay: per trial the median time from a "
              "change of the ground-truth intention to the first tick the tracker agrees, mean ± std over "
              "trials; missed: changes never matched before the next, per trial.", ""]
    return lines


def study_markdown(rows: Sequence[Mapping[str, Any]], title: str = "Sweep summary",
                   setting_keys: Sequence[str] = ()) -> str:
    """``summary.md``: Table I over every trial, then the study statistics (:func:`_block_lines`).

    Every statistic is over the trials that ran cleanly: Table I's mean ± std, the 95 %
    intervals of the means, the paired differences HIT − coexistence and HIT − cooperation
    (:func:`paired_differences`), and the trackers beside their majority-class baseline. A
    sweep that varies ``setting_keys`` as well gets them per setting (the systems pair within
    a setting), after the Table I of all its trials pooled.
    """
    lines = [summary_markdown(summarize(rows), title).rstrip("\n"), ""]
    if not setting_keys:
        lines += _block_lines(rows, "##", table_one=False)
    else:
        for name, group in group_rows(rows, setting_keys):
            lines += [f"## {name}", "", *_block_lines(group, "###")]
    return "\n".join(lines).rstrip("\n") + "\n"


def _tex_escape(text: str) -> str:
    for a, b in (("\\", r"\textbackslash{}"), ("&", r"\&"), ("%", r"\%"), ("_", r"\_"), ("#", r"\#")):
        text = text.replace(a, b)
    return text


def summary_latex(summary: Sequence[SystemSummary]) -> str:
    """LaTeX ``tabular`` (booktabs) in the layout of Table I."""
    head = ["System", *(t.replace("(s)", "(sec)") for _, t, _ in SUMMARY_METRICS)]
    lines = [
        "% Generated by hit_sim.sweep: mean $\\pm$ sample std over trials.",
        "\\begin{tabular}{l" + "c" * len(SUMMARY_METRICS) + "}",
        "    \\toprule",
        "    " + " & ".join(head) + " \\\\",
        "    \\midrule",
    ]
    for row in summary:
        cells = [_cell(row.stats[k], d, "$\\pm$") for k, _, d in SUMMARY_METRICS]
        lines.append("    " + " & ".join([_tex_escape(row.label), *cells]) + " \\\\")
    lines += ["    \\bottomrule", "\\end{tabular}"]
    return "\n".join(lines) + "\n"
