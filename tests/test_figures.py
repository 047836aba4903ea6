"""Tests for hit_sim.study.figures: the plotted data matches the trace, files are written."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest

from hit_sim.study.figures import (
    most_likely,
    sweep_figure,
    tracking_figure,
    trajectory_force_figure,
    write_sweep_figure,
    write_trial_figures,
)

LOW = ("part_1", "part_2", "part_3", "part_4", "prep_area", "failure_recovery")
HIGH = ("coexistence", "cooperation")


def _trace(n: int = 60, seed: int = 0) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    t = np.arange(n) / 30.0
    gt_low = np.repeat(np.arange(6), -(-n // 6))[:n]
    p_low = rng.dirichlet(np.ones(6), n)
    gt_high = (gt_low == 5).astype(int)
    p_high = rng.dirichlet(np.ones(2), n)
    mode = (np.arange(n) % 20 >= 15).astype(int)
    human_force = np.where(mode[:, None] == 1, [[3.0, 4.0, 0.0]], 0.0)
    ft_force = rng.normal(0.0, 1.0, (n, 3))
    tcp = np.stack([np.cos(t), np.sin(t), 0.8 + 0.1 * t], axis=1)
    return {
        "t": t, "gt_low": gt_low, "gt_high": gt_high, "p_low": p_low, "p_high": p_high,
        "mode": mode, "human_force": human_force, "ft_force": ft_force, "tcp": tcp,
        "wrist_true": tcp, "wrist_tracked": tcp,
        "low_labels": np.array(LOW), "high_labels": np.array(HIGH),
    }


def test_most_likely_marks_untracked_rows() -> None:
    p = np.array([[0.1, 0.9], [np.nan, np.nan], [0.6, np.nan], [0.5, 0.5]])
    np.testing.assert_array_equal(most_likely(p), [1, -1, 0, 0])


def test_tracking_figure_plots_every_tick() -> None:
    trace = _trace(n=45)
    fig, data = tracking_figure(trace)
    n = trace["t"].size
    expected = {"low_truth", "low_tracked", "high_truth", "high_tracked"}
    expected |= {f"p_low/{s}" for s in LOW} | {f"p_high/{s}" for s in HIGH}
    assert set(data.points) == expected
    assert all(count == n for count in data.points.values())
    np.testing.assert_array_equal(data.values["low_truth"], trace["gt_low"])
    np.testing.assert_array_equal(data.values["low_tracked"], np.argmax(trace["p_low"], axis=1))
    np.testing.assert_array_equal(data.values["high_tracked"], np.argmax(trace["p_high"], axis=1))
    np.testing.assert_array_equal(data.values["p_low/part_3"], trace["p_low"][:, 2])
    assert len(fig.axes) >= 4


def test_tracking_title_shows_accuracy() -> None:
    trace = _trace(n=30)
    trace["p_low"] = np.eye(6)[trace["gt_low"]]  # perfect low-level tracking
    trace["p_high"] = np.eye(2)[1 - trace["gt_high"]]  # always wrong at the high level
    fig, _ = tracking_figure(trace)
    titles = [ax.get_title(loc="left") for ax in fig.axes]
    assert "low-level intention (frame-wise accuracy 100.0 %)" in titles
    assert "high-level intention (frame-wise accuracy 0.0 %)" in titles


def test_trajectory_force_figure_splits_path_by_module() -> None:
    trace = _trace(n=40)
    _, data = trajectory_force_figure(trace)
    mode = trace["mode"]
    np.testing.assert_array_equal(data.values["tcp_coexistence"], trace["tcp"][mode == 0])
    np.testing.assert_array_equal(data.values["tcp_cooperation"], trace["tcp"][mode == 1])
    assert data.points["tcp_coexistence"] + data.points["tcp_cooperation"] == 40
    assert data.points["ft_force_norm"] == data.points["human_force_norm"] == 40
    # |(3, 4, 0)| = 5 N while cooperating, 0 otherwise.
    np.testing.assert_allclose(data.values["human_force_norm"], np.where(mode == 1, 5.0, 0.0))


def test_missing_trace_key_is_named() -> None:
    trace = _trace()
    del trace["ft_force"]
    with pytest.raises(ValueError, match=r"^trace lacks ft_force needed for the trajectory/force figure "
                                         r"\(expected keys: t, tcp, mode, ft_force, human_force\)$"):
        trajectory_force_figure(trace)


def test_write_trial_figures_writes_pngs(tmp_path: Path) -> None:
    paths = write_trial_figures(_trace(), {"system": "hit", "seed": 1}, tmp_path / "out")
    assert [p.name for p in paths] == ["tracking.png", "trajectory_force.png"]
    for path, size in zip(paths, [(7.0, 10.0), (4.5, 11.0)], strict=True):
        image = iio.imread(path)
        assert image.shape[:2] == (round(size[0] * 120), round(size[1] * 120))
        assert image[..., :3].std() > 10.0  # not blank


def _rows() -> list[dict[str, object]]:
    rows: list[dict[str, object]] = []
    for i, value in enumerate([90.0, 100.0, 110.0]):
        rows.append({"system": "hit", "completion_time": str(value), "automated_path": 3.0 + i,
                     "guided_path": 0.5, "human_force": "0.4", "human_energy": None,
                     "failures": i % 2})
        rows.append({"system": "coexistence", "completion_time": value + 10.0,
                     "automated_path": "4.0", "guided_path": "", "human_force": "null",
                     "human_energy": "", "failures": "1"})
    return rows


def test_sweep_figure_mean_std_and_na_skipped() -> None:
    _, data = sweep_figure(_rows())
    np.testing.assert_array_equal(data.values["completion_time/systems"], ["coexistence", "hit"])
    np.testing.assert_allclose(data.values["completion_time/mean"], [110.0, 100.0])
    np.testing.assert_allclose(data.values["completion_time/std"], [10.0, 10.0])  # ddof = 1
    np.testing.assert_allclose(data.values["automated_path/std"], [0.0, 1.0])
    # N/A for coexistence: only hit is plotted; human energy is N/A everywhere: no panel.
    np.testing.assert_array_equal(data.values["guided_path/systems"], ["hit"])
    assert data.points["human_force/mean"] == 1
    assert not any(k.startswith("human_energy") for k in data.values)


def test_write_sweep_figure(tmp_path: Path) -> None:
    path = write_sweep_figure(_rows(), tmp_path / "sweep.png")
    assert iio.imread(path).shape[1] == 5 * 3 * 120  # five panels with values
    with pytest.raises(ValueError, match=r"^sweep_figure needs at least one result row, got 0 rows$"):
        write_sweep_figure([], tmp_path / "empty.png")


def test_figures_leave_the_matplotlib_backend_alone(tmp_path: Path) -> None:
    code = (
        "import sys, matplotlib\n"
        "matplotlib.use('svg')\n"
        "import numpy as np\n"
        "from hit_sim.study.figures import write_sweep_figure\n"
        f"write_sweep_figure([{{'system': 'hit', 'completion_time': 1.0}}], {str(tmp_path / 'a.png')!r})\n"
        "print(matplotlib.get_backend(), 'matplotlib.pyplot' in sys.modules)\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            timeout=60)
    assert result.returncode == 0, result.stderr
    assert result.stdout.split() == ["svg", "False"]
    assert (tmp_path / "a.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
