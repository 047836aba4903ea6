"""Discrete Bayes filter over intentions (paper Eqs. 1 and 3) and the prediction-model protocol.

Convention: ``transition[i, j] = P(g_{t+T_p} = j | g_t = i)`` (rows sum to one, Eq. 2).
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np

from hit_sim.errors import ConfigError
from hit_sim.intention._checks import SUM_TOL, as_distribution, check_int, has_nan_or_posinf


@runtime_checkable
class PredictionModel(Protocol):
    """Prediction model of paper Eqs. 4-6 for m intentions.

    ``log_likelihood`` returns ``log P(x^h_{t+1:t+T_p} | x^{h,r}_{1:t}, x^r, g)`` for every
    intention g, given the human's recent positions and the robot's state. The robot's
    state enters as in Eq. 6: it conditions the human's next positions (e.g. the
    failure-recovery goal sits at the robot's end effector), its own dynamics factor out.
    """

    def log_likelihood(self, history_human: np.ndarray, robot_state: Any = None) -> np.ndarray:
        """Args: history_human (T, 3) [m], oldest first; robot_state model-specific.

        Returns: (m,) log-likelihoods (``-inf`` allowed, not all).
        """
        ...


def check_transition(transition: np.ndarray, name: str = "transition") -> np.ndarray:
    """Return ``transition`` as a float (m, m) row-stochastic array or raise ConfigError."""
    t = np.asarray(transition, dtype=float)
    if t.ndim != 2 or t.shape[0] != t.shape[1] or t.shape[0] == 0:
        raise ConfigError(f"{name} must be a square (m, m) matrix with m >= 1, got shape {t.shape}")
    if not np.all(np.isfinite(t)) or np.any(t < 0.0):
        raise ConfigError(f"{name} must be finite and non-negative")
    rows = t.sum(axis=1)
    if np.any(np.abs(rows - 1.0) > SUM_TOL):
        raise ConfigError(f"{name} rows must sum to 1, got row sums {rows.tolist()}")
    return t


def normalise_log(log_likelihood: np.ndarray, log_prior: np.ndarray) -> np.ndarray:
    """Posterior ∝ exp(log_likelihood) * exp(log_prior), computed without overflow.

    Raises ValueError when every intention has zero posterior mass.
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        s = log_likelihood + log_prior
    top = np.max(s)
    if not np.isfinite(top):
        raise ValueError(
            "likelihood times prior is zero for every intention; the observation is "
            "impossible under the model (check the likelihood or raise the model noise): got "
            f"log_likelihood {np.asarray(log_likelihood).tolist()} and log_prior {np.asarray(log_prior).tolist()}"
        )
    p = np.exp(s - top)
    return p / p.sum()


class BayesFilter:
    """Recursive Bayes filter over m discrete intentions (paper Eqs. 1 and 3).

    Args:
        transition: (m, m) row-stochastic matrix, e.g. ``transition_matrix(m, alpha)``.
        prior: (m,) initial distribution; uniform when None.

    ``predict()`` applies Eq. 1, ``update(likelihood)`` Eq. 3. An all-zero likelihood
    (or one that is zero wherever the prior is positive) raises ValueError and leaves
    the posterior unchanged.
    """

    def __init__(self, transition: np.ndarray, prior: np.ndarray | None = None) -> None:
        self._transition = check_transition(transition)
        m = self._transition.shape[0]
        self._prior0 = np.full(m, 1.0 / m) if prior is None else as_distribution(prior, "prior", m)
        self._posterior = self._prior0.copy()

    @property
    def n_intentions(self) -> int:
        """Number of intentions m."""
        return self._transition.shape[0]

    @property
    def transition(self) -> np.ndarray:
        """(m, m) transition matrix (a copy)."""
        return self._transition.copy()

    @property
    def posterior(self) -> np.ndarray:
        """(m,) current distribution over intentions (a copy)."""
        return self._posterior.copy()

    def reset(self, prior: np.ndarray | None = None) -> None:
        """Return to the initial prior (or to ``prior`` when given)."""
        if prior is None:
            self._posterior = self._prior0.copy()
        else:
            self._posterior = as_distribution(prior, "prior", self.n_intentions)

    def predict(self) -> np.ndarray:
        """Eq. 1: P(g_{t+T_p} | x_{1:t}) = sum_g P(g_{t+T_p} | g) P(g | x_{1:t}). Returns (m,)."""
        self._posterior = self._posterior @ self._transition
        return self._posterior.copy()

    def update(self, likelihood: np.ndarray) -> np.ndarray:
        """Eq. 3: multiply by ``likelihood`` (m,) >= 0 and normalise. Returns the posterior (m,)."""
        lik = self._check_vector(likelihood, "likelihood")
        if (lik < 0.0).any() or has_nan_or_posinf(lik):
            raise ValueError(f"likelihood must be finite and non-negative, got {lik.tolist()}")
        with np.errstate(divide="ignore"):
            return self.update_log(np.log(lik))

    def update_log(self, log_likelihood: np.ndarray) -> np.ndarray:
        """Eq. 3 with log-likelihoods (m,) (``-inf`` = impossible). Returns the posterior (m,)."""
        ll = self._check_vector(log_likelihood, "log_likelihood")
        if has_nan_or_posinf(ll):
            raise ValueError(f"log_likelihood must not contain NaN or +inf, got {ll.tolist()}")
        with np.errstate(divide="ignore"):
            log_prior = np.log(self._posterior)
        self._posterior = normalise_log(ll, log_prior)
        return self._posterior.copy()

    def step(self, likelihood: np.ndarray | None = None, *,
             log_likelihood: np.ndarray | None = None) -> np.ndarray:
        """``predict()`` then ``update`` (or ``update_log``); give exactly one of the two."""
        if (likelihood is None) == (log_likelihood is None):
            raise ValueError("give exactly one of likelihood or log_likelihood, got "
                             f"{'neither' if likelihood is None else 'both'}")
        self.predict()
        if likelihood is not None:
            return self.update(likelihood)
        return self.update_log(log_likelihood)  # type: ignore[arg-type]

    def _check_vector(self, v: np.ndarray, name: str) -> np.ndarray:
        a = np.asarray(v, dtype=float)
        if a.shape != (self.n_intentions,):
            raise ValueError(f"{name} must have shape ({self.n_intentions},), got {a.shape}")
        return a


class PeriodicBayesTracker:
    """Feeds one human position per tick and runs predict + update every ``period_ticks``.

    Args:
        model: any PredictionModel over the filter's m intentions.
        bayes_filter: the BayesFilter to drive.
        period_ticks: T_p, ticks between filter steps (e.g. 6 for 5 Hz on a 30 Hz stream).
        history_len: number of most recent positions handed to the model (>= period_ticks + 1).
    """

    def __init__(self, model: PredictionModel, bayes_filter: BayesFilter, period_ticks: int,
                 history_len: int) -> None:
        self.model = model
        self.filter = bayes_filter
        self.period_ticks = check_int(period_ticks, "period_ticks", 1)
        self.history_len = check_int(history_len, "history_len", self.period_ticks + 1)
        self._history = np.zeros((self.history_len, 3))
        self._count = 0

    def tick(self, human_pos: np.ndarray, robot_state: Any = None) -> np.ndarray:
        """Append ``human_pos`` (3,) [m]; every T_p ticks (once the history is full) run Eq. 1 + Eq. 3.

        Returns the current posterior (m,).
        """
        x = np.asarray(human_pos, dtype=float)
        if x.shape != (3,) or not np.all(np.isfinite(x)):
            raise ValueError(f"human_pos must be a finite (3,) position, got {x!r}")
        self._history[:-1] = self._history[1:]
        self._history[-1] = x
        self._count += 1
        if self._count >= self.history_len and (self._count - self.history_len) % self.period_ticks == 0:
            ll = self.model.log_likelihood(self._history.copy(), robot_state)
            return self.filter.step(log_likelihood=ll)
        return self.filter.posterior

    def reset(self) -> None:
        """Clear the history and reset the filter."""
        self._history[:] = 0.0
        self._count = 0
        self.filter.reset()
