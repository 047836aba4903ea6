"""The paper's figures from a trial trace, and the sweep's Table I as a bar chart.

- ``tracking.png`` (paper Fig. 6): the most likely intention over time at the
  low and the high level as colour bars beside the ground truth, with the
  probability curves.
- ``trajectory_force.png`` (paper Fig. 5): the TCP path in 3-D coloured by
  the active module (blue coexistence, orange cooperation) and the force over
  time (F/T force magnitude and the human's force).
- ``sweep.png``: each Table I metric per system, mean ± std.

Figures are built on ``matplotlib.figure.Figure`` with the Agg canvas, never
through pyplot, so they neither need a display nor change a user's backend.
Each ``*_figure`` function also returns :class:`PlotData`, the data it
plotted, so that tests can check a figure against its trace.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = [
    "MODE_COLORS",
    "TABLE_METRICS",
    "PlotData",
    "most_likely",
    "sweep_figure",
    "tracking_figure",
    "trajectory_force_figure",
    "write_sweep_figure",
    "write_trial_figures",
]

# Paper Fig. 5: "Blue denotes coexistence mode and orange denotes cooperation mode".
MODE_COLORS: tuple[str, str] = ("tab:blue", "tab:orange")
MODE_NAMES: tuple[str, str] = ("coexistence", "cooperation")

# (metric key, axis title) in the order of the paper's Table I.
TABLE_METRICS: tuple[tuple[str, str], ...] = (
    ("completion_time", "Completion time (s)"),
    ("automated_path", "Automated path (m)"),
    ("guided_path", "Guided path (m)"),
    ("human_force", "Human force (N)"),
    ("human_energy", "Human energy (J)"),
    ("failures", "Number of failures"),
)
_SYSTEM_ORDER: tuple[str, ...] = ("coexistence", "cooperation", "hit")
_DPI = 120


@dataclass(frozen=True)
class PlotData:
    """What a figure plotted.

    Attributes:
        points: number of plotted samples (ticks, or systems for the sweep) per series.
        values: the plotted values per series (y data, or index sequences for colour bars).
    """

    points: Mapping[str, int] = field(default_factory=dict)
    values: Mapping[str, np.ndarray] = field(default_factory=dict)


class _Recorder:
    def __init__(self) -> None:
        self.points: dict[str, int] = {}
        self.values: dict[str, np.ndarray] = {}

    def add(self, name: str, values: np.ndarray) -> None:
        arr = np.asarray(values)
        self.points[name] = int(arr.shape[0])
        self.values[name] = arr.copy()

    def result(self) -> PlotData:
        return PlotData(dict(self.points), dict(self.values))


def _new_figure(width_in: float, height_in: float) -> Figure:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width_in, height_in), dpi=_DPI, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _require(trace: Mapping[str, Any], keys: Sequence[str], what: str) -> None:
    missing = [k for k in keys if k not in trace]
    if missing:
        raise ValueError(f"trace lacks {', '.join(missing)} needed for the {what} figure (expected keys: {', '.join(keys)})")


def _labels(trace: Mapping[str, Any], key: str, count: int, default: Sequence[str]) -> list[str]:
    if key in trace:
        labels = [str(s) for s in np.asarray(trace[key]).tolist()]
    elif len(default) == count:
        labels = list(default)
    else:
        labels = [str(i) for i in range(count)]
    if len(labels) != count:
        raise ValueError(f"trace '{key}' has {len(labels)} names for {count} probability columns")
    return labels


def most_likely(probs: np.ndarray) -> np.ndarray:
    """(n,) index of the most likely intention per row of (n, k) probabilities; -1 where a row is all NaN."""
    p = np.asarray(probs, dtype=float)
    valid = ~np.all(np.isnan(p), axis=1)
    out = np.full(p.shape[0], -1, dtype=np.int64)
    if np.any(valid):
        out[valid] = np.argmax(np.where(np.isnan(p[valid]), -np.inf, p[valid]), axis=1)
    return out


def _tick_edges(t: np.ndarray) -> np.ndarray:
    """(n + 1,) bin edges around tick times, each tick covering up to the next one."""
    if t.size == 1:
        return np.array([t[0], t[0] + 1.0 / 30.0])
    dt_last = t[-1] - t[-2]
    return np.concatenate([t, [t[-1] + dt_last]])


def _colour_bars(ax: Any, t: np.ndarray, rows: Sequence[tuple[str, np.ndarray]],
                 labels: Sequence[str], colours: Sequence[Any]) -> None:
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    k = len(labels)
    grid = np.ma.masked_less(np.vstack([np.asarray(r, dtype=float) for _, r in rows]), 0)
    cmap = ListedColormap(list(colours))
    ax.pcolormesh(_tick_edges(t), np.arange(len(rows) + 1), grid, cmap=cmap, vmin=-0.5,
                  vmax=k - 0.5, shading="flat")
    ax.set_yticks(np.arange(len(rows)) + 0.5, [name for name, _ in rows])
    ax.set_ylim(len(rows), 0)
    handles = [Patch(color=colours[j], label=labels[j]) for j in range(k)]
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize="small",
              frameon=False)


def tracking_figure(trace: Mapping[str, Any],
                    metrics: Mapping[str, Any] | None = None) -> tuple[Figure, PlotData]:
    """Paper Fig. 6: tracked vs true intentions at both levels, with probability curves.

    Args:
        trace: needs ``t`` (n,), ``gt_low`` (n,), ``gt_high`` (n,), ``p_low`` (n, k),
            ``p_high`` (n, 2); ``low_labels``/``high_labels`` name the columns.
        metrics: optional; the tracking accuracies go into the title.

    Returns:
        The figure and the plotted data: series ``low_truth``, ``low_tracked``,
        ``high_truth``, ``high_tracked`` (index sequences) and ``p_low/<label>``,
        ``p_high/<label>`` (probability curves).
    """
    from matplotlib import colormaps

    _require(trace, ("t", "gt_low", "gt_high", "p_low", "p_high"), "tracking")
    t = np.asarray(trace["t"], dtype=float)
    p_low = np.asarray(trace["p_low"], dtype=float)
    p_high = np.asarray(trace["p_high"], dtype=float)
    low_labels = _labels(trace, "low_labels", p_low.shape[1], ())
    high_labels = _labels(trace, "high_labels", p_high.shape[1], MODE_NAMES)
    rec = _Recorder()
    fig = _new_figure(10.0, 7.0)
    axes = fig.subplots(4, 1, sharex=True, height_ratios=[1.0, 2.2, 0.8, 1.6])
    tab10 = colormaps["tab10"].colors

    levels = (
        ("low", p_low, np.asarray(trace["gt_low"]), low_labels, [tab10[j % 10] for j in range(len(low_labels))]),
        ("high", p_high, np.asarray(trace["gt_high"]), high_labels, list(MODE_COLORS)[:len(high_labels)]
         if len(high_labels) <= 2 else [tab10[j % 10] for j in range(len(high_labels))]),
    )
    for row, (name, probs, truth, labels, colours) in enumerate(levels):
        tracked = most_likely(probs)
        truth = truth.astype(np.int64)
        rec.add(f"{name}_truth", truth)
        rec.add(f"{name}_tracked", tracked)
        bar_ax, curve_ax = axes[2 * row], axes[2 * row + 1]
        _colour_bars(bar_ax, t, [("truth", truth), ("tracked", tracked)], labels, colours)
        accuracy = float(np.mean(tracked == truth)) if t.size else math.nan
        bar_ax.set_title(f"{name}-level intention (frame-wise accuracy {100 * accuracy:.1f} %)",
                         fontsize="medium", loc="left")
        for j, label in enumerate(labels):
            curve_ax.plot(t, probs[:, j], color=colours[j], lw=1.2, label=label)
            rec.add(f"p_{name}/{label}", probs[:, j])
        curve_ax.set_ylim(-0.03, 1.03)
        curve_ax.set_ylabel("probability")
        curve_ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time (s)")
    if metrics:
        fig.suptitle(_title(metrics), fontsize="medium")
    return fig, rec.result()


def _title(metrics: Mapping[str, Any]) -> str:
    parts = [f"{k} {metrics[k]}" for k in ("system", "subject", "seed") if k in metrics]
    if metrics.get("completion_time") is not None:
        parts.append(f"completion {float(metrics['completion_time']):.1f} s")
    return ", ".join(parts)


def _mode_runs(mode: np.ndarray) -> list[tuple[int, int, int]]:
    """(start, stop, mode) of the runs of equal mode, stop exclusive."""
    if mode.size == 0:
        return []
    change = np.flatnonzero(np.diff(mode)) + 1
    starts = np.concatenate([[0], change])
    stops = np.concatenate([change, [mode.size]])
    return [(int(a), int(b), int(mode[a])) for a, b in zip(starts, stops, strict=True)]


def trajectory_force_figure(trace: Mapping[str, Any],
                            metrics: Mapping[str, Any] | None = None) -> tuple[Figure, PlotData]:
    """Paper Fig. 5: TCP path coloured by active module, and force over time.

    Args:
        trace: needs ``t`` (n,), ``tcp`` (n, 3) [m], ``mode`` (n,),
            ``ft_force`` (n, 3) [N], ``human_force`` (n, 3) [N].
        metrics: optional; what ran goes into the title.

    Returns:
        The figure and the plotted data: ``tcp_coexistence`` and
        ``tcp_cooperation`` (the path's points per module, (m, 3)),
        ``ft_force_norm`` and ``human_force_norm`` (n,) [N].
    """
    from matplotlib.lines import Line2D
    from mpl_toolkits.mplot3d.art3d import Line3DCollection

    _require(trace, ("t", "tcp", "mode", "ft_force", "human_force"), "trajectory/force")
    t = np.asarray(trace["t"], dtype=float)
    tcp = np.asarray(trace["tcp"], dtype=float)
    mode = np.asarray(trace["mode"]).astype(np.int64)
    ft_norm = np.linalg.norm(np.asarray(trace["ft_force"], dtype=float), axis=1)
    human_norm = np.linalg.norm(np.asarray(trace["human_force"], dtype=float), axis=1)
    rec = _Recorder()
    fig = _new_figure(11.0, 4.5)
    ax3d = fig.add_subplot(1, 2, 1, projection="3d")
    ax_f = fig.add_subplot(1, 2, 2)

    # Each segment takes the module of the tick it starts from.
    if tcp.shape[0] > 1:
        segments = np.stack([tcp[:-1], tcp[1:]], axis=1)
        colours = [MODE_COLORS[m] if m in (0, 1) else "grey" for m in mode[:-1]]
        ax3d.add_collection3d(Line3DCollection(segments, colors=colours, linewidths=1.5))
    for m, name in enumerate(MODE_NAMES):
        rec.add(f"tcp_{name}", tcp[mode == m])
    if tcp.size:
        lo, hi = tcp.min(axis=0), tcp.max(axis=0)
        centre, half = 0.5 * (lo + hi), max(0.5 * float(np.max(hi - lo)), 0.01)
        ax3d.set_xlim(centre[0] - half, centre[0] + half)
        ax3d.set_ylim(centre[1] - half, centre[1] + half)
        ax3d.set_zlim(centre[2] - half, centre[2] + half)
    ax3d.set_xlabel("x (m)")
    ax3d.set_ylabel("y (m)")
    ax3d.set_zlabel("z (m)")
    ax3d.set_title("TCP path", fontsize="medium")
    ax3d.legend(handles=[Line2D([], [], color=c, label=n) for c, n in zip(MODE_COLORS, MODE_NAMES,
                                                                          strict=True)],
                loc="upper left", fontsize="small")

    for start, stop, m in _mode_runs(mode):
        if m == 1:
            edges = _tick_edges(t)
            ax_f.axvspan(edges[start], edges[stop], color=MODE_COLORS[1], alpha=0.15, lw=0)
    ax_f.plot(t, ft_norm, color="black", lw=1.0, label="F/T force |F|")
    ax_f.plot(t, human_norm, color=MODE_COLORS[1], lw=1.2, label="human force |F_h|")
    rec.add("ft_force_norm", ft_norm)
    rec.add("human_force_norm", human_norm)
    ax_f.set_xlabel("time (s)")
    ax_f.set_ylabel("force (N)")
    ax_f.set_title("force (shaded: cooperation)", fontsize="medium")
    ax_f.grid(alpha=0.3)
    ax_f.legend(loc="upper right", fontsize="small")
    if metrics:
        fig.suptitle(_title(metrics), fontsize="medium")
    return fig, rec.result()


def separation_figure(trace: Mapping[str, Any],
                      metrics: Mapping[str, Any] | None = None) -> tuple[Figure, PlotData]:
    """Speed and separation monitoring over one trial: the separation and S_p, and the TCP speed.

    Args:
        trace: needs ``t`` (n,), ``separation`` (n,) [m], ``ssm_sp`` (n,) [m], ``tcp_speed`` (n,)
            [m/s], ``mode`` (n,); ``separation_tracked`` (n,) [m] where present and finite (the
            monitor's own measurement) is drawn too.
        metrics: optional; what ran goes into the title.

    Returns:
        The figure and the plotted data: ``separation``, ``ssm_sp``, ``tcp_speed`` (n,) and
        ``short`` (n,) bool, the ticks whose separation fell short of S_p.
    """
    _require(trace, ("t", "separation", "ssm_sp", "tcp_speed", "mode"), "separation")
    t = np.asarray(trace["t"], dtype=float)
    sep = np.asarray(trace["separation"], dtype=float)
    sp = np.asarray(trace["ssm_sp"], dtype=float)
    speed = np.asarray(trace["tcp_speed"], dtype=float)
    mode = np.asarray(trace["mode"]).astype(np.int64)
    short = sep < sp
    rec = _Recorder()
    fig = _new_figure(9.0, 5.0)
    ax_d = fig.add_subplot(2, 1, 1)
    ax_v = fig.add_subplot(2, 1, 2, sharex=ax_d)
    edges = _tick_edges(t)
    for start, stop, m in _mode_runs(mode):
        if m == 1:
            for ax in (ax_d, ax_v):
                ax.axvspan(edges[start], edges[stop], color=MODE_COLORS[1], alpha=0.15, lw=0)
    ax_d.plot(t, sep, color="black", lw=1.0, label="separation (the simulated person)")
    tracked = np.asarray(trace.get("separation_tracked", np.full_like(sep, np.nan)), dtype=float)
    if np.isfinite(tracked).any():  # a monitored system: what its monitor measured
        ax_d.plot(t, tracked, color="0.45", lw=0.8, ls="--", label="separation (the tracked person)")
    ax_d.plot(t, sp, color="tab:red", lw=1.0, label="S_p (ISO/TS 15066)")
    ax_d.fill_between(t, 0.0, 1.0, where=short, transform=ax_d.get_xaxis_transform(), color="tab:red",
                      alpha=0.12, lw=0, label="separation < S_p")
    ax_d.set_ylim(0.0, max(0.1, float(np.nanmax(np.minimum(np.maximum(sep, sp), 1.5))) * 1.05) if t.size else 1.0)
    ax_d.set_ylabel("distance (m)")
    ax_d.grid(alpha=0.3)
    ax_d.legend(loc="upper right", fontsize="small")
    ax_v.plot(t, speed, color=MODE_COLORS[0], lw=1.0, label="TCP speed")
    ax_v.set_xlabel("time (s)")
    ax_v.set_ylabel("speed (m/s)")
    ax_v.grid(alpha=0.3)
    ax_v.legend(loc="upper right", fontsize="small")
    for key, value in (("separation", sep), ("ssm_sp", sp), ("tcp_speed", speed), ("short", short)):
        rec.add(key, value)
    ax_d.set_title(f"speed and separation monitoring (shaded {MODE_COLORS[1].removeprefix('tab:')}: cooperation)",
                    fontsize="medium")
    if metrics:
        fig.suptitle(_title(metrics), fontsize="medium")
    return fig, rec.result()


def write_trial_figures(trace: Mapping[str, np.ndarray], metrics: Mapping[str, Any],
                        out_dir: str | Path) -> list[Path]:
    """Write ``tracking.png``, ``trajectory_force.png`` and ``separation.png`` for one trial.

    Args:
        trace: the ``trace.npz`` contents (:mod:`hit_sim.study.trace`; docs/outputs.md, "trace.npz").
        metrics: the ``metrics.json`` contents (used for titles).
        out_dir: folder to write into (created if missing).

    Returns:
        The paths written, tracking first.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    makers = [("tracking.png", tracking_figure), ("trajectory_force.png", trajectory_force_figure)]
    if all(k in trace for k in ("separation", "ssm_sp", "tcp_speed")):  # (traces written before SSM lack them)
        makers.append(("separation.png", separation_figure))
    for name, make in makers:
        fig, _ = make(trace, metrics)
        path = out / name
        fig.savefig(path, dpi=_DPI)
        paths.append(path)
    return paths


def _as_number(value: Any) -> float | None:
    """A metric value as a float; None for N/A (None, '', 'null', 'nan', non-numbers)."""
    if value is None:
        return None
    if isinstance(value, (bool, np.bool_)):
        return float(value)
    if isinstance(value, str):
        text = value.strip().lower()
        if text in ("", "none", "null", "nan", "n/a", "na"):
            return None
        if text in ("true", "false"):
            return float(text == "true")
        try:
            number = float(text)
        except ValueError:
            return None
    else:
        try:
            number = float(value)
        except (TypeError, ValueError):
            return None
    return None if math.isnan(number) else number


def _system_order(systems: set[str]) -> list[str]:
    known = [s for s in _SYSTEM_ORDER if s in systems]
    return known + sorted(systems - set(known))


def sweep_figure(rows: Sequence[Mapping[str, Any]]) -> tuple[Figure, PlotData]:
    """Each Table I metric per system as a bar with mean ± std error bars.

    Args:
        rows: one mapping per trial (``results.csv`` rows or metrics dicts) with
            ``system`` and the metric keys; values may be strings as read from CSV.
            N/A values (None, empty, 'null') are skipped; a metric with no value
            for any system gets no panel.

    Returns:
        The figure and the plotted data: per metric ``<metric>/mean``,
        ``<metric>/std`` over the systems that have values, ``<metric>/systems``.
    """
    if not rows:
        raise ValueError(f"sweep_figure needs at least one result row, got {len(rows)} rows")
    missing = [i for i, r in enumerate(rows) if "system" not in r]
    if missing:
        raise ValueError(f"result row {missing[0]} has no 'system' key, got keys {sorted(map(str, rows[missing[0]]))}")
    systems = _system_order({str(r["system"]) for r in rows})
    panels: list[tuple[str, str, list[str], np.ndarray, np.ndarray]] = []
    for key, title in TABLE_METRICS:
        names, means, stds = [], [], []
        for system in systems:
            values = [v for r in rows if str(r["system"]) == system
                      and (v := _as_number(r.get(key))) is not None]
            if values:
                arr = np.asarray(values, dtype=float)
                names.append(system)
                means.append(float(arr.mean()))
                stds.append(float(arr.std(ddof=1)) if arr.size > 1 else 0.0)
        if names:
            panels.append((key, title, names, np.asarray(means), np.asarray(stds)))

    rec = _Recorder()
    fig = _new_figure(3.0 * max(len(panels), 1), 3.6)
    if not panels:
        ax = fig.add_subplot(1, 1, 1)
        ax.text(0.5, 0.5, "no Table I metric has a value", ha="center", va="center")
        ax.set_axis_off()
        return fig, rec.result()
    axes = np.atleast_1d(fig.subplots(1, len(panels)))
    colours = {s: c for s, c in zip(systems, _system_colours(systems), strict=True)}
    for ax, (key, title, names, means, stds) in zip(axes, panels, strict=True):
        x = np.arange(len(names))
        ax.bar(x, means, yerr=stds, capsize=4, color=[colours[n] for n in names],
               edgecolor="black", lw=0.6)
        ax.set_xticks(x, names, rotation=20)
        ax.set_title(title, fontsize="medium")
        ax.grid(axis="y", alpha=0.3)
        rec.add(f"{key}/mean", means)
        rec.add(f"{key}/std", stds)
        rec.add(f"{key}/systems", np.asarray(names))
    return fig, rec.result()


def _system_colours(systems: Sequence[str]) -> list[Any]:
    from matplotlib import colormaps

    fixed = {"coexistence": MODE_COLORS[0], "cooperation": MODE_COLORS[1], "hit": "tab:green"}
    spare = iter(colormaps["tab10"].colors[3:])
    return [fixed[s] if s in fixed else next(spare, "grey") for s in systems]


def write_sweep_figure(rows: Sequence[Mapping[str, Any]], path: str | Path) -> Path:
    """Write :func:`sweep_figure` of the rows to ``path`` (PNG); returns the path."""
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig, _ = sweep_figure(rows)
    fig.savefig(out, dpi=_DPI)
    return out
