"""Mutable Intention Filter (MIF) with the Intention-aware Linear Model (ILM), paper §IV-C.

Follows the algorithm of the MIF authors' public code (mifwlstm; Huang et al. 2021) as
summarised below and in docs/models.md, "Intention tracking"; the implementation is ours. An
update is one numba-compiled pass over the particles (``hit_sim.intention._kernels``): no Python
loop per particle.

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

from typing import Any

import numpy as np

from hit_sim.errors import ConfigError
from hit_sim.intention._checks import (
    as_half_sizes,
    as_points,
    as_position,
    check_int,
    check_range,
)
from hit_sim.intention._kernels import mif_step, mutate_into, mutate_weighted_into
from hit_sim.intention.prior import N_GOALS
from hit_sim.registry import LOW_TRACKERS

#: Extra ILM steps U{2..9} added to floor(d / v̄) (the heuristic of the authors' mifwlstm code).
ILM_EXTRA_STEPS = (2, 9)
#: Below this mean step length [m/sample] the wrist is treated as still (chosen: it only avoids d / 0).
MIN_STEP_M = 1e-9
ESTIMATES = ("weights", "share")


@LOW_TRACKERS.register("mif")  # the tracker a scenario names with tracking.low.kind: mif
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
        transition: a learned task prior (:class:`hit_sim.intention.prior.TaskPrior`): a particle
            that mutates goes to intention j with probability P(j | its intention, the task state
            of :meth:`set_task_state`); None (default): uniformly among the others, Eq. 2.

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
        transition: Any = None,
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
        # A learned task prior (hit_sim.intention.prior.TaskPrior): the mutation's time-varying
        # transition; None is Eq. 2 (uniform among the others).
        if transition is not None and k != N_GOALS:
            raise ConfigError(f"a task prior needs the {N_GOALS} goals of the work cell (got {k})")
        self.transition = transition
        self._task_state: tuple[bool, ...] = (False,) * (N_GOALS - 1)
        self._k = k
        self._n = k * self.particles_per_intention
        self._buf = np.zeros((self.window + 1, 3))
        # Per intention: the low corner of its goal box and the box's extent (the ILM's samples).
        self._boxes = np.hstack([self._centers - self._half, 2.0 * self._half])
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

    def mutate(self, intentions: np.ndarray, u: np.ndarray | None = None) -> np.ndarray:
        """Mutation step on an (N,) array of intention indices; returns a new array.

        Each entry switches with probability ``mutation_prob`` to one of the other k - 1
        intentions drawn uniformly (Eq. 2 with alpha = 1 - p). ``u`` (N,) are the uniform
        draws in [0, 1) it uses (drawn from the filter's generator when None): entry n
        switches when u_n < p, and u_n / p, uniform given the switch, picks the new intention.
        """
        g = np.asarray(intentions)
        if g.ndim != 1 or not np.issubdtype(g.dtype, np.integer):
            raise ValueError(f"intentions must be a 1-D integer array, got {g.dtype} {g.shape}")
        p = self.mutation_prob
        if self._k == 1 or p == 0.0:
            return g.copy()
        if u is None:
            u = self._rng.random(g.shape)
        u = np.ascontiguousarray(u, dtype=float)
        if u.shape != g.shape:
            raise ValueError(f"u must have the shape of intentions {g.shape}, got {u.shape}")
        out = np.empty_like(g)
        mutate_into(g, u, p, self._k, out)
        return out

    def set_task_state(self, assembled: tuple[bool, ...]) -> None:
        """The pairs assembled now (what the robot is told), for a learned transition's next goal."""
        self._task_state = tuple(bool(a) for a in assembled)

    def _filter_step(self) -> None:
        # One block of uniforms per update: mutation, goal sample (3), extra ILM steps, resampling.
        u = self._rng.random((self._n, 6))
        new_intent = np.empty_like(self._intent)
        prob = np.empty(self._k)
        intent, p = self._intent, self.mutation_prob
        if self.transition is not None and p > 0.0:  # Eq. 2 generalised, then the rest as before
            intent = np.empty_like(self._intent)
            mutate_weighted_into(self._intent, np.ascontiguousarray(u[:, 0]), p,
                                 self.transition.weights(self._task_state), intent)
            p = 0.0
        mif_step(self._buf, intent, u, self._boxes, p, self.tau,
                 ILM_EXTRA_STEPS[0], ILM_EXTRA_STEPS[1] - ILM_EXTRA_STEPS[0] + 1, MIN_STEP_M,
                 self.estimate == "weights", new_intent, prob)
        self._intent = new_intent
        self._prob = prob
        self._n_updates += 1
