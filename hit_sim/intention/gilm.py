"""Gaussian Intention-aware Linear Model (GILM), paper Eq. 12.

    x_{t+1} = x_t + d̃ (g - x_t) / ||g - x_t|| + w_t,   w_t ~ N(0, sigma^2 I_3)

d̃ is the average step length [m/sample] over the observation window (mean of the
per-sample step norms). Choices where the paper is silent:

- A goal *region* is an axis-aligned box; ``g`` is the point of the box nearest to
  x_t (``goal_point="nearest"``, default) or its centre (``"center"``).
- The step is clamped so the prediction never overshoots the goal point:
  mean = x_t + min(d̃, ||g - x_t||) (g - x_t)/||g - x_t||; inside a box the mean is x_t.
- The failure-recovery (FR) goal is the ball of radius ``fr_radius`` around the robot's
  gripper (the cell passes the Hand-E housing's centre, where the hand takes hold), which
  moves: its position is passed in at every call, either once (3,) or per sample (T, 3)
  aligned with the wrist history.
"""

from __future__ import annotations

import numpy as np

from hit_sim.errors import ConfigError
from hit_sim.intention._checks import as_half_sizes, as_points, check_int, check_range
from hit_sim.intention._kernels import gilm_sq_errors

GOAL_POINTS = ("nearest", "center")
_NO_TCP = np.zeros((0, 3))  # no failure-recovery goal


class GaussianILM:
    """Log-likelihoods of recent wrist motion under each goal (Eq. 12); a PredictionModel.

    Args:
        goal_centers: (k, 3) region centres, world frame [m].
        goal_half_sizes: region half sizes [m]: scalar, (3,) or (k, 3).
        sigma: process noise std per sample [m] (> 0).
        fr_radius: radius [m] of the failure-recovery goal around the TCP; None = no FR goal.
            When given, the FR goal is appended last (index k).
        n_predict: number of most recent transitions scored (T_p); None = all in the history.
        min_step: floor on the average step d̃ [m per sample].
        goal_point: ``"nearest"`` (nearest box point) or ``"center"``.
    """

    def __init__(
        self,
        goal_centers: np.ndarray,
        goal_half_sizes: float | np.ndarray = 0.0,
        *,
        sigma: float = 0.02,
        fr_radius: float | None = None,
        n_predict: int | None = None,
        goal_point: str = "nearest",
        min_step: float = 0.0,
    ) -> None:
        self._centers = as_points(goal_centers, "goal_centers")
        k = self._centers.shape[0]
        self._half = as_half_sizes(goal_half_sizes, "goal_half_sizes", k)
        self.sigma = check_range(sigma, "sigma", 1e-9, np.inf)
        self.fr_radius = None if fr_radius is None else check_range(fr_radius, "fr_radius", 0.0, np.inf)
        self.n_predict = None if n_predict is None else check_int(n_predict, "n_predict", 1)
        if goal_point not in GOAL_POINTS:
            raise ConfigError(f"goal_point must be one of {GOAL_POINTS}, got {goal_point!r}")
        self.goal_point = goal_point
        self.min_step = check_range(min_step, "min_step", 0.0, np.inf)
        self._k = k
        self._lo = self._centers - self._half
        self._hi = self._centers + self._half

    @property
    def n_goals(self) -> int:
        """Number of goals scored: k regions, plus one when the FR goal is on."""
        return self._k + (self.fr_radius is not None)

    def log_likelihood(self, history_human: np.ndarray, robot_state: np.ndarray | None = None
                       ) -> np.ndarray:
        """Log-likelihood of the last T_p transitions of ``history_human`` under every goal.

        Args:
            history_human: (T, 3) wrist positions [m], oldest first, T >= 2 (and
                T >= n_predict + 1). d̃ is computed over all T samples.
            robot_state: TCP position [m], (3,) or (T, 3); required when the FR goal is on.

        Returns:
            (n_goals,) log-likelihoods (finite).
        """
        hist = np.ascontiguousarray(history_human, dtype=float)
        if hist.ndim != 2 or hist.shape[1] != 3 or hist.shape[0] < 2:
            raise ValueError(f"history_human must have shape (T, 3) with T >= 2, got {hist.shape}")
        if not np.isfinite(hist).all():
            raise ValueError("history_human must be finite, got non-finite values in rows "
                             f"{np.flatnonzero(~np.isfinite(hist).all(axis=1)).tolist()}")
        n_tr = hist.shape[0] - 1
        n = n_tr if self.n_predict is None else self.n_predict
        if n > n_tr:
            raise ValueError(f"history_human has {n_tr} transitions, fewer than n_predict = {n}")
        if self.fr_radius is not None:
            tcp = self._robot_history(robot_state, hist.shape[0])
        else:
            tcp = _NO_TCP
        sq = np.empty(self.n_goals)
        gilm_sq_errors(hist, self._lo, self._hi, self._centers, self.goal_point == "nearest", tcp,
                       0.0 if self.fr_radius is None else self.fr_radius, n, self.min_step, sq)
        return -0.5 * sq / self.sigma**2 - 3 * n * np.log(self.sigma * np.sqrt(2.0 * np.pi))

    def _robot_history(self, robot_state: np.ndarray | None, t: int) -> np.ndarray:
        """The TCP position per history sample (t, 3), from (3,) (held still) or (t, 3)."""
        if robot_state is None:
            raise ValueError(f"robot_state (TCP position [m]) is required when fr_radius is set "
                             f"(fr_radius={self.fr_radius}), got None")
        tcp = np.asarray(robot_state, dtype=float)
        if tcp.shape == (3,):
            tcp = np.tile(tcp, (t, 1))
        elif tcp.shape != (t, 3):
            raise ValueError(f"robot_state must have shape (3,) or ({t}, 3), got {tcp.shape}")
        if not np.isfinite(tcp).all():
            raise ValueError("robot_state must be finite, got non-finite values in rows "
                             f"{np.flatnonzero(~np.isfinite(tcp).all(axis=1)).tolist()}")
        return np.ascontiguousarray(tcp)


def gilm_sq_errors_reference(hist: np.ndarray, lo: np.ndarray, hi: np.ndarray, centers: np.ndarray,
                             nearest: bool, tcp: np.ndarray, fr_radius: float, n: int,
                             min_step: float) -> np.ndarray:
    """The compiled ``gilm_sq_errors`` written with numpy arrays (the readable form).

    Args and units as ``hit_sim.intention._kernels.gilm_sq_errors``; returns the (k,) or
    (k + 1,) summed squared errors [m^2] instead of writing them into an array.
    ``tests/test_intention_two_level.py`` checks that the two agree.
    """
    d_mean = max(float(np.mean(np.linalg.norm(np.diff(hist, axis=0), axis=1))), min_step)
    x, x_next = hist[-n - 1:-1], hist[-n:]  # (n, 3) the scored transitions x_t -> x_{t+1}

    def toward(goal: np.ndarray) -> np.ndarray:
        """Mean of x_{t+1}: a step of min(d̃, |g - x_t|) toward the goal points (n, 3)."""
        v = goal - x
        dist = np.linalg.norm(v, axis=1)
        step = np.minimum(d_mean, dist) / np.where(dist > 0.0, dist, 1.0)
        return x + step[:, None] * v

    errors = []
    for j in range(len(centers)):
        goal = np.clip(x, lo[j], hi[j]) if nearest else np.broadcast_to(centers[j], x.shape)
        errors.append(np.sum((x_next - toward(goal)) ** 2))
    if len(tcp):
        # FR: the nearest point of the ball around the TCP; inside it the hand moves with the TCP.
        c, c_next = tcp[-n - 1:-1], tcp[-n:]
        off = x - c
        r = np.linalg.norm(off, axis=1)
        surface = c + fr_radius * off / np.where(r > 0.0, r, 1.0)[:, None]
        mean = np.where((r <= fr_radius)[:, None], x + (c_next - c), toward(surface))
        errors.append(np.sum((x_next - mean) ** 2))
    return np.array(errors)
