"""Writing results without half-written files, and the sweep tables.

Every file goes to a temporary name in the same folder first and is renamed
over the target (``os.replace`` is atomic on POSIX), so a killed process leaves
either the old file, the new file, or a stray ``.tmp`` that readers ignore.
A whole trial folder is staged the same way (:func:`staged_dir`).

The sweep tables: ``results.csv`` (one row per trial, every metric) and the
Table I summary (rows = systems; mean ± std of completion time, automated
path, guided path, human force, human energy, failures).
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
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hit_sim.errors import OutputError

__all__ = [
    "METRIC_ORDER",
    "SUMMARY_METRICS",
    "SYSTEM_LABELS",
    "MetricStats",
    "StagedFolder",
    "SystemSummary",
    "atomic_write_bytes",
    "atomic_write_json",
    "atomic_write_text",
    "check_out_path",
    "format_csv_value",
    "mean_std",
    "staged_dir",
    "summarize",
    "summary_latex",
    "summary_markdown",
    "to_jsonable",
    "write_csv",
    "write_trace_npz",
]

# metrics.json keys in DESIGN.md order; unknown extra keys follow, sorted.
METRIC_ORDER: tuple[str, ...] = (
    "system", "subject", "seed", "task_sequence", "completed", "completion_time",
    "automated_path", "guided_path", "human_force", "human_energy", "failures",
    "push_attempts", "failed_pushes", "adjustments", "tracking_accuracy_low",
    "tracking_accuracy_high", "majority_share_low", "majority_share_high", "tracking_delay_low",
    "tracking_missed_low", "tracking_delay_high", "tracking_missed_high", "min_separation",
    "unintended_contacts", "max_part_force", "max_human_contact_force", "termination",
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

    Returns:
        ``out`` made absolute.

    Raises:
        OutputError: one line naming ``what``, the path and what is wrong.
    """
    final = Path(os.path.abspath(out))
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
            raise OutputError(f"{self.what}: cannot create {self.final} ({exc.strerror or exc})") from None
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
    """Mean and sample standard deviation (ddof = 1; 0 for a single value) over ``n`` trials."""

    mean: float
    std: float
    n: int


@dataclass(frozen=True)
class SystemSummary:
    """One row of the Table I summary.

    Attributes:
        system: system name as in the scenario (``hit``).
        label: row title (``HIT System``).
        trials: trials of this system in the sweep.
        errors: of those, trials that raised or diverged (left out of the statistics).
        stats: per summary metric, the statistics, or None where every value is null.
    """

    system: str
    label: str
    trials: int
    errors: int
    stats: Mapping[str, MetricStats | None]


def mean_std(values: Sequence[float]) -> MetricStats:
    """Mean and sample std (ddof = 1, 0.0 for one value) of a non-empty sequence."""
    if not values:
        raise ValueError("mean_std needs at least one value")
    arr = np.asarray(values, dtype=float)
    std = float(arr.std(ddof=1)) if arr.size > 1 else 0.0
    return MetricStats(mean=float(arr.mean()), std=std, n=int(arr.size))


def summarize(rows: Sequence[Mapping[str, Any]]) -> list[SystemSummary]:
    """Group sweep rows by ``system`` and compute the Table I statistics.

    Args:
        rows: one mapping per trial with ``system``, ``error`` (None/empty when
            the trial ran cleanly) and the metric keys (None where null).

    Returns:
        Rows for the paper's systems in the paper's order, then any others in
        order of first appearance.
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
        clean = [r for r in mine if not r.get("error")]
        stats: dict[str, MetricStats | None] = {}
        for key, _, _ in SUMMARY_METRICS:
            values = [float(r[key]) for r in clean if r.get(key) is not None]
            stats[key] = mean_std(values) if values else None
        out.append(SystemSummary(system, SYSTEM_LABELS.get(system, system), len(mine),
                                 len(mine) - len(clean), stats))
    return out


def _cell(stats: MetricStats | None, decimals: int, pm: str) -> str:
    if stats is None:
        return "N/A"
    if stats.n == 1:  # one trial has no spread to report
        return f"{stats.mean:.{decimals}f}"
    return f"{stats.mean:.{decimals}f}{pm}{stats.std:.{decimals}f}"


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"


def summary_markdown(summary: Sequence[SystemSummary], title: str = "Sweep summary") -> str:
    """Markdown table in the layout of Table I (mean ± std; N/A where null)."""
    head = ["System", *(t for _, t, _ in SUMMARY_METRICS)]
    lines = [
        f"# {title}",
        "",
        "| " + " | ".join(head) + " |",
        "|" + "|".join(["---"] + [":---:"] * len(SUMMARY_METRICS)) + "|",
    ]
    for row in summary:
        cells = [_cell(row.stats[k], d, " ± ") for k, _, d in SUMMARY_METRICS]
        lines.append("| " + " | ".join([row.label, *cells]) + " |")
    lines.append("")
    lines.append("Mean ± sample standard deviation over trials (the mean alone from a single trial); "
                 "N/A where the system has no such quantity.")
    for row in summary:
        note = f"- {row.label}: {_count(row.trials, 'trial')}"
        if row.errors:
            note += f", {row.errors} with errors (left out)"
        lines.append(note)
    return "\n".join(lines) + "\n"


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
