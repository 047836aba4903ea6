"""Hierarchical Intention Tracking over any number of levels (paper Eqs. 7-11).

Levels are ordered bottom (l = 0, the intentions the prediction model scores) to top
(l = L - 1). Every level has its intention labels and alpha^l (Eq. 2). Every level below
the top has a conditional ``C^l[i, j] = P(g^l = i | x_{1:t}, g^{l+1} = j)``, shape
(m_l, m_{l+1}), columns summing to one, given as

- a relation matrix R >= 0: ``C[:, j] ∝ R[:, j] * P(g^l | x_{1:t})`` (the level's predicted
  marginal). With a 0/1 mask this is exactly Eq. 11: the lower-level probabilities
  renormalised over the intentions that belong to the higher value;
- a callable ``f(predicted_marginal (m_l,)) -> (m_l, m_{l+1})``;
- None: then it must be passed to ``step`` (e.g. from an external low-level filter).

One ``step(likelihood)`` with the bottom-level likelihood P(x_new | g^0):

1. predict every level's marginal (Eq. 1) and build its conditional;
2. climb: ``P(x | g^{l+1} = j) = sum_i P(x | g^l = i) C^l[i, j]`` (Eq. 7), up to the top;
3. Bayes filter at the top (Eqs. 1, 3);
4. descend (Eq. 8): ``P(g^l) = sum_j C'^l[:, j] P(g^{l+1} = j)``. With
   ``update_conditional=True`` (default) C' is the conditional updated by this step's
   likelihood, ``C'[i, j] ∝ P(x | g^l = i) C[i, j]``, which makes the result the exact
   posterior of the chain g^{L-1} -> ... -> g^0 -> x. With False, C' = C as Eq. 8 is written
   (used when C already includes the newest observation, as the MIF output does).

All likelihoods are handled in the log domain. A one-level hierarchy is exactly a flat
BayesFilter.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from hit_sim.errors import ConfigError
from hit_sim.intention._checks import SUM_TOL, as_distribution, check_range, has_nan_or_posinf
from hit_sim.intention.bayes import BayesFilter
from hit_sim.intention.transition import transition_matrix

Conditional = np.ndarray | Callable[[np.ndarray], np.ndarray] | None


@dataclass(frozen=True)
class Level:
    """One level of the hierarchy.

    Attributes:
        labels: names of the level's intentions (m_l of them).
        alpha: Eq. 2 parameter of this level, in [0, 1].
        conditional: relation matrix (m_l, m_{l+1}), callable or None (see module doc);
            must be None for the top level.
        update_conditional: descend with the conditional updated by this step's likelihood.
        prior: (m_l,) initial marginal; uniform when None.
    """

    labels: tuple[str, ...]
    alpha: float
    conditional: Conditional = None
    update_conditional: bool = True
    prior: np.ndarray | None = None


def _logsumexp_cols(a: np.ndarray) -> np.ndarray:
    """log sum_i exp(a[i, j]) per column, -inf for all -inf columns."""
    top = np.max(a, axis=0)
    safe = np.where(np.isfinite(top), top, 0.0)
    with np.errstate(divide="ignore"):
        return safe + np.log(np.sum(np.exp(a - safe), axis=0))


class HierarchicalTracker:
    """Hierarchical intention tracker (Eqs. 7-11), bottom level first.

    Args:
        levels: at least one Level, bottom first; the last is the top.
    """

    def __init__(self, levels: Sequence[Level]) -> None:
        if len(levels) == 0:
            raise ConfigError("levels must hold at least one Level")
        self.levels = tuple(levels)
        self._sizes = [len(lv.labels) for lv in self.levels]
        self._transitions = []
        self._priors = []
        for l_idx, lv in enumerate(self.levels):
            m = self._sizes[l_idx]
            if m == 0:
                raise ConfigError(f"level {l_idx} has no labels")
            check_range(lv.alpha, f"levels[{l_idx}].alpha", 0.0, 1.0)
            self._transitions.append(transition_matrix(m, lv.alpha))
            self._priors.append(np.full(m, 1.0 / m) if lv.prior is None
                                else as_distribution(lv.prior, f"levels[{l_idx}].prior", m))
            top = l_idx == len(self.levels) - 1
            if top and lv.conditional is not None:
                raise ConfigError("the top level must have conditional=None")
            if not top and isinstance(lv.conditional, np.ndarray | list | tuple):
                r = np.asarray(lv.conditional, dtype=float)
                want = (m, len(self.levels[l_idx + 1].labels))
                if r.shape != want:
                    raise ConfigError(f"levels[{l_idx}].conditional must have shape {want}, got {r.shape}")
                if not np.all(np.isfinite(r)) or np.any(r < 0) or np.any(r.sum(axis=0) <= 0):
                    raise ConfigError(f"levels[{l_idx}].conditional must be non-negative with a "
                                      "positive sum in every column")
        self._top = BayesFilter(self._transitions[-1], self._priors[-1])
        self.reset()

    @property
    def n_levels(self) -> int:
        """Number of levels L."""
        return len(self.levels)

    @property
    def posteriors(self) -> tuple[np.ndarray, ...]:
        """Marginal posterior of every level, bottom first (copies)."""
        return tuple(b.copy() for b in self._marginals[:-1]) + (self._top.posterior,)

    @property
    def top_posterior(self) -> np.ndarray:
        """Posterior of the top level (a copy); ``posteriors[-1]`` without the other levels."""
        return self._top.posterior

    def reset(self) -> None:
        """Return every level to its prior."""
        self._top.reset()
        self._marginals = [p.copy() for p in self._priors]

    def step(self, likelihood: np.ndarray | None = None, *,
             log_likelihood: np.ndarray | None = None,
             conditionals: dict[int, np.ndarray] | None = None) -> tuple[np.ndarray, ...]:
        """Run one filter period with the bottom-level (log-)likelihood (m_0,).

        Args:
            likelihood / log_likelihood: exactly one, P(x_new | g^0) for each bottom intention.
            conditionals: per-level conditionals (m_l, m_{l+1}) overriding the Level's
                (required for levels whose ``conditional`` is None).

        Returns:
            The marginal posterior of every level, bottom first.
        """
        if (likelihood is None) == (log_likelihood is None):
            raise ValueError("give exactly one of likelihood or log_likelihood, got "
                             f"{'neither' if likelihood is None else 'both'}")
        m0 = self._sizes[0]
        if likelihood is not None:
            lik = np.asarray(likelihood, dtype=float)
            if lik.shape != (m0,) or (~np.isfinite(lik) | (lik < 0)).any():
                raise ValueError(f"likelihood must be a finite non-negative ({m0},) array, "
                                 f"got shape {lik.shape}: {lik.tolist()}")
            with np.errstate(divide="ignore"):
                ll = np.log(lik)
        else:
            ll = np.asarray(log_likelihood, dtype=float)
            if ll.shape != (m0,) or has_nan_or_posinf(ll):
                raise ValueError(f"log_likelihood must be a ({m0},) array without NaN or +inf, "
                                 f"got shape {ll.shape}: {ll.tolist()}")
        conditionals = conditionals or {}
        n_lv = self.n_levels
        log_liks = [ll]
        conds: list[np.ndarray] = []
        for l_idx in range(n_lv - 1):
            predicted = self._marginals[l_idx] @ self._transitions[l_idx]  # Eq. 1
            c = self._conditional(l_idx, predicted, conditionals.get(l_idx))
            conds.append(c)
            with np.errstate(divide="ignore"):
                log_c = np.log(c)
            log_liks.append(_logsumexp_cols(log_liks[-1][:, None] + log_c))  # Eq. 7
        self._top.predict()
        top_post = self._top.update_log(log_liks[-1])
        # Descend, Eq. 8.
        post = top_post
        new_marginals: list[np.ndarray] = [top_post]
        for l_idx in range(n_lv - 2, -1, -1):
            c = conds[l_idx]
            if self.levels[l_idx].update_conditional:
                with np.errstate(divide="ignore", invalid="ignore"):
                    log_post = log_liks[l_idx][:, None] + np.log(c) - log_liks[l_idx + 1][None, :]
                c = np.where(np.isfinite(log_liks[l_idx + 1])[None, :], np.exp(log_post), c)
                c = np.nan_to_num(c, nan=0.0)
            post = c @ post
            post = post / post.sum()
            new_marginals.append(post)
        self._marginals = new_marginals[::-1]
        return self.posteriors

    def _conditional(self, l_idx: int, predicted: np.ndarray,
                     override: np.ndarray | None) -> np.ndarray:
        lv = self.levels[l_idx]
        want = (self._sizes[l_idx], self._sizes[l_idx + 1])
        if override is not None:
            c = np.asarray(override, dtype=float)
        elif lv.conditional is None:
            raise ValueError(f"level {l_idx} has no conditional: pass conditionals={{{l_idx}: C}} "
                             f"(got none, and levels[{l_idx}].conditional is None)")
        elif callable(lv.conditional):
            c = np.asarray(lv.conditional(predicted), dtype=float)
        else:
            r = np.asarray(lv.conditional, dtype=float)
            c = r * predicted[:, None]
            sums = c.sum(axis=0)
            # A column whose intentions all have zero predicted mass falls back to R itself.
            ok = sums > 0.0
            return np.where(ok[None, :], c / np.where(ok, sums, 1.0)[None, :],
                            r / r.sum(axis=0)[None, :])
        if c.shape != want or (~np.isfinite(c) | (c < 0.0)).any():
            raise ValueError(f"conditional of level {l_idx} must be a finite non-negative {want} array, "
                             f"got shape {c.shape}: {c.tolist()}")
        if (np.abs(c.sum(axis=0) - 1.0) > 1e3 * SUM_TOL).any():
            raise ValueError(f"conditional of level {l_idx}: columns must sum to 1, "
                             f"got {c.sum(axis=0).tolist()}")
        return c
