"""Mutable Intention Filter (MIF) with the Intention-aware Linear Model (ILM), paper §IV-C.

Follows the algorithm of the MIF authors' public code (mifwlstm; Huang et al. 2021) as
summarised in DESIGN.md; the implementation is ours and fully vectorised over particles.

One filter update (every ``update_every`` samples once ``window + 1`` samples are held):

1. Mutation (prediction, Eq. 2): each particle switches with probability ``p`` to an
   intention drawn uniformly among the *other* k - 1 intentions, which is exactly Eq. 2
   with alpha = 1 - p.
2. ILM prediction: every particle draws a goal uniformly inside its intention's box and
   predicts a straight line from the window's starting point ``x_0`` toward it at the
   window's average speed v̄ (mean step length over the window [m/sample]), in
   ``n = floor(d / v̄) + U{2..9}`` steps (d = distance from x_0 to the goal sample); the
   prediction stops at the goal (clamped).
3. Weighting: ``w ∝ exp(-tau * AOE)``, AOE = mean L2 distance [m] between the prediction
   and the last T_f = ``window`` observed points x_1 .. x_{T_f}.
4. Probabilities: weight mass per intention (the expected particle share after
   resampling; the authors' ``get_intention_probability``), or, with
   ``estimate="share"``, the particle share after resampling.
5. Multinomial resampling; weights reset to uniform.
"""

from __future__ import annotations

import numpy as np

from hit_sim.errors import ConfigError
from hit_sim.intention._checks import (
    as_half_sizes,
    as_points,
    as_position,
    check_int,
    check_range,
)

#: Extra ILM steps U{2..9} added to floor(d / v̄) (authors' heuristic, DESIGN.md).
ILM_EXTRA_STEPS = (2, 9)
#: Below this mean step length [m/sample] the wrist is treated as still (avoids d / 0).
MIN_STEP_M = 1e-9
ESTIMATES = ("weights", "share")


class MutableIntentionFilter:
    """Particle filter over k goal regions; one wrist position per call.

    Args:
        goal_centers: (k, 3) centres of the goal boxes, world frame [m].
        goal_half_sizes: half sizes of the boxes [m]: scalar, (3,) or (k, 3). Goal samples
            are drawn uniformly inside each box (redrawn at every update).
        rng: random generator; ``np.random.default_rng(0)`` when None.
        mutation_prob: p, per update, in [0, 1] (default 0.01, authors' code).
        particles_per_intention: particles per goal (default 40; total N = 40 k).
        window: T_f [samples] compared with the ILM prediction (default 20).
        update_every: filter update every this many samples (default 2).
        tau: weight temperature [1/m] (default 10).
        estimate: ``"weights"`` (default) or ``"share"``, see module docstring.

    Before ``window + 1`` samples have arrived, ``update`` returns the current
    probabilities (uniform after construction or ``reset``).
    """

    def __init__(
        self,
        goal_centers: np.ndarray,
        goal_half_sizes: float | np.ndarray = 0.02,
        *,
        rng: np.random.Generator | None = None,
        mutation_prob: float = 0.01,
        particles_per_intention: int = 40,
        window: int = 20,
        update_every: int = 2,
        tau: float = 10.0,
        estimate: str = "weights",
    ) -> None:
        self._centers = as_points(goal_centers, "goal_centers")
        k = self._centers.shape[0]
        self._half = as_half_sizes(goal_half_sizes, "goal_half_sizes", k)
        if rng is not None and not isinstance(rng, np.random.Generator):
            raise ConfigError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        self._rng = rng if rng is not None else np.random.default_rng(0)
        self.mutation_prob = check_range(mutation_prob, "mutation_prob", 0.0, 1.0)
        self.particles_per_intention = check_int(particles_per_intention, "particles_per_intention", 1)
        self.window = check_int(window, "window", 1)
        self.update_every = check_int(update_every, "update_every", 1)
        self.tau = check_range(tau, "tau", 0.0, np.inf)
        if estimate not in ESTIMATES:
            raise ConfigError(f"estimate must be one of {ESTIMATES}, got {estimate!r}")
        self.estimate = estimate
        self._k = k
        self._n = k * self.particles_per_intention
        self._buf = np.zeros((self.window + 1, 3))
        # Step indices 1..T_f of the compared points, as a (1, T_f) row.
        self._steps = np.arange(1, self.window + 1, dtype=float)[None, :]
        self.reset()

    @property
    def n_goals(self) -> int:
        """Number of goals k."""
        return self._k

    @property
    def n_particles(self) -> int:
        """Total number of particles N = k * particles_per_intention."""
        return self._n

    @property
    def probabilities(self) -> np.ndarray:
        """(k,) current probabilities over the goals, in the order given (a copy)."""
        return self._prob.copy()

    @property
    def particle_intentions(self) -> np.ndarray:
        """(N,) intention index held by each particle (a copy)."""
        return self._intent.copy()

    @property
    def n_updates(self) -> int:
        """Number of filter updates run since the last reset."""
        return self._n_updates

    def reset(self) -> None:
        """Forget the history: equal particle counts per intention, uniform probabilities."""
        self._intent = np.repeat(np.arange(self._k), self.particles_per_intention)
        self._prob = np.full(self._k, 1.0 / self._k)
        self._count = 0
        self._n_updates = 0
        self._buf[:] = 0.0

    def update(self, position: np.ndarray) -> np.ndarray:
        """Feed one wrist position (3,) [m]; returns the (k,) probabilities over the goals."""
        x = as_position(position, "position")
        self._buf[:-1] = self._buf[1:]
        self._buf[-1] = x
        self._count += 1
        full = self._count - (self.window + 1)
        if full >= 0 and full % self.update_every == 0:
            self._filter_step()
        return self._prob.copy()

    def mutate(self, intentions: np.ndarray) -> np.ndarray:
        """Mutation step on an (N,) array of intention indices; returns a new array.

        Each entry switches with probability ``mutation_prob`` to one of the other k - 1
        intentions drawn uniformly (Eq. 2 with alpha = 1 - p). Uses the filter's generator.
        """
        g = np.asarray(intentions)
        if self._k == 1 or self.mutation_prob == 0.0:
            return g.copy()
        switch = self._rng.random(g.shape) < self.mutation_prob
        shift = self._rng.integers(1, self._k, size=g.shape)
        return np.where(switch, (g + shift) % self._k, g)

    def _filter_step(self) -> None:
        rng = self._rng
        intent = self.mutate(self._intent)
        start = self._buf[0]
        observed = self._buf[1:]  # (T_f, 3)
        steps = self._buf[1:] - self._buf[:-1]
        v_mean = float(np.sqrt(np.einsum("kj,kj->k", steps, steps)).mean())
        # ILM goal samples, uniform inside each particle's box.
        lo = self._centers[intent] - self._half[intent]
        goals = lo + 2.0 * self._half[intent] * rng.random((self._n, 3))
        delta = goals - start  # (N, 3)
        dist = np.sqrt(np.einsum("nj,nj->n", delta, delta))
        n_steps = np.floor(dist / max(v_mean, MIN_STEP_M)) + rng.integers(
            ILM_EXTRA_STEPS[0], ILM_EXTRA_STEPS[1] + 1, size=self._n)
        frac = np.minimum(self._steps / n_steps[:, None], 1.0)  # (N, T_f)
        # prediction - observation = a_k + f_nk delta_n with a_k = x_0 - x_k; expand the
        # squared norm so only (N, T_f) arrays are formed.
        a = start - observed  # (T_f, 3)
        sq = (np.einsum("kj,kj->k", a, a)[None, :] + 2.0 * frac * (delta @ a.T)
              + frac**2 * np.einsum("nj,nj->n", delta, delta)[:, None])
        aoe = np.sqrt(np.maximum(sq, 0.0)).mean(axis=1)  # (N,) [m]
        logw = -self.tau * aoe
        w = np.exp(logw - logw.max())
        w /= w.sum()
        idx = np.searchsorted(np.cumsum(w), rng.random(self._n) * (1.0 - 1e-12))
        idx = np.minimum(idx, self._n - 1)
        if self.estimate == "weights":
            prob = np.bincount(intent, weights=w, minlength=self._k)
        self._intent = intent[idx]
        if self.estimate == "share":
            prob = np.bincount(self._intent, minlength=self._k).astype(float)
        self._prob = prob / prob.sum()
        self._n_updates += 1
