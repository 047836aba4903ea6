"""A learned hidden Markov model of the person's low-level intention, and a nearest-goal baseline.

Paper §VI: "generalize our framework from rule-based intentions to latent human states learned
from variational inference or MCMC, and compare performance with these learning-based methods".
:class:`LearnedHMM` is such a learned latent-state tracker, registered as the low-level tracker
``hmm`` beside the MIF. Its hidden state is the intention (parts 1-4, the preparation area); it
observes, each 30 Hz sample, the tracked wrist's position and its velocity (the difference of
two samples); the emissions are one Gaussian per intention over those six numbers, the transition
a 5 x 5 matrix per sample. It filters online (the forward recursion: predict with the transition,
weigh by the emission, normalise).

Learning (:func:`learn_hmm`) is maximum likelihood from labelled recordings (the training split's
ground truth: the simulated person's intentions are known at every tick of the training data):
each intention's emission mean and covariance (with a small ridge), and the transition's counts
with a pseudo-count of 1 (Laplace's rule). :func:`refine_em` then runs Baum-Welch (EM) on the
recordings' wrist tracks alone, without labels, from that start: latent states learned from the
motion, as the paper's future work has them. The emissions are in the work cell's frame: a
model learned on one layout tracks that layout.

:class:`NearestGoal` (``nearest``) is the baseline a learned tracker must beat: a softmax of the
negative distance from the wrist to each goal's centre.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from hit_sim.errors import ConfigError
from hit_sim.intention.prior import N_GOALS, read_model
from hit_sim.registry import LOW_TRACKERS

FORMAT = "hit_sim-hmm"
RIDGE = 1e-6  # [m^2, (m/sample)^2] added to each emission covariance's diagonal (chosen: keeps it invertible)
NEAREST_SCALE = 0.05  # [m] the baseline's softmax length (chosen: a region's half side)


def _features(positions: np.ndarray) -> np.ndarray:
    """(T, 6) position and per-sample velocity (zero for the first) of (T, 3) positions."""
    v = np.zeros_like(positions)
    v[1:] = positions[1:] - positions[:-1]
    return np.hstack([positions, v])


class HMMModel:
    """The learned parameters: ``means`` (5, 6), ``covs`` (5, 6, 6), ``transition`` (5, 5), ``start`` (5,)."""

    def __init__(self, means: np.ndarray, covs: np.ndarray, transition: np.ndarray, start: np.ndarray) -> None:
        self.means = np.asarray(means, float)
        self.covs = np.asarray(covs, float)
        self.transition = np.asarray(transition, float)
        self.start = np.asarray(start, float)
        shapes = {"means": (N_GOALS, 6), "covs": (N_GOALS, 6, 6), "transition": (N_GOALS, N_GOALS), "start": (N_GOALS,)}
        for name, shape in shapes.items():
            arr = getattr(self, name)
            if arr.shape != shape or not np.all(np.isfinite(arr)):
                raise ConfigError(f"HMM model: {name} must be {shape} finite numbers (got shape {arr.shape})")
        rows = self.transition.sum(axis=1)
        if self.transition.min() < 0 or not np.allclose(rows, 1.0) or self.start.min() < 0 \
                or not np.isclose(self.start.sum(), 1.0):
            raise ConfigError("HMM model: transition rows and start must be probability distributions")
        try:
            np.linalg.cholesky(self.covs)
        except np.linalg.LinAlgError:
            raise ConfigError("HMM model: every emission covariance must be symmetric positive definite") from None
        self._inv = np.linalg.inv(self.covs)
        self._logdet = np.linalg.slogdet(self.covs)[1]

    def log_emission(self, feature: np.ndarray) -> np.ndarray:
        """(5,) log density of one (6,) feature under each intention's Gaussian (up to a constant)."""
        d = feature[None, :] - self.means
        return -0.5 * (np.einsum("ki,kij,kj->k", d, self._inv, d) + self._logdet)

    def save(self, path: str | Path) -> None:
        Path(path).write_text(json.dumps({"format": FORMAT, "version": 1, "means": self.means.tolist(),
                                          "covs": self.covs.tolist(), "transition": self.transition.tolist(),
                                          "start": self.start.tolist()}), encoding="utf-8")

    @classmethod
    def load(cls, path: str | Path) -> HMMModel:
        """Raises ConfigError (one line) for a missing, malformed or out-of-version file."""
        data = read_model(path, "HMM model", FORMAT, "hit_sim.intention.hmm.HMMModel.save")
        try:
            return cls(data["means"], data["covs"], data["transition"], data["start"])
        except (KeyError, TypeError, ValueError) as exc:
            raise ConfigError(f"HMM model {path}: malformed ({type(exc).__name__}: {' '.join(str(exc).split())[:200]}; "
                              "expected means, covs, transition and start as learn_hmm writes them)") from None
        except ConfigError as exc:
            raise ConfigError(f"HMM model {path}: {str(exc).removeprefix('HMM model: ')}") from None


def learn_hmm(recordings: Iterable[Mapping[str, Any]]) -> HMMModel:
    """Maximum-likelihood parameters from labelled recordings (``gt_low`` and ``wrist_tracked``;
    ticks with no track or with failure recovery are left out)."""
    feats: list[list[np.ndarray]] = [[] for _ in range(N_GOALS)]
    trans = np.ones((N_GOALS, N_GOALS))  # Laplace
    start = np.ones(N_GOALS)
    for rec in recordings:
        w = np.asarray(rec["wrist_tracked"], float)
        gt = np.asarray(rec["gt_low"])
        ok = np.all(np.isfinite(w), axis=1)
        f = _features(np.where(ok[:, None], w, 0.0))
        ok[1:] &= ok[:-1]  # a velocity needs two tracked samples
        prev = None
        for t in np.flatnonzero(ok):
            g = int(gt[t])
            if not 0 <= g < N_GOALS:
                prev = None
                continue
            feats[g].append(f[t])
            if prev is None:
                start[g] += 1
            else:
                trans[prev, g] += 1
            prev = g
    if any(len(x) < 2 for x in feats):
        raise ConfigError("learn_hmm: every intention needs at least two labelled samples (got "
                          f"{[len(x) for x in feats]})")
    means = np.array([np.mean(x, axis=0) for x in feats])
    covs = np.array([np.cov(np.asarray(x).T) + RIDGE * np.eye(6) for x in feats])
    return HMMModel(means, covs, trans / trans.sum(axis=1, keepdims=True), start / start.sum())


def _segments(recordings: Iterable[Mapping[str, Any]]) -> list[np.ndarray]:
    """The (T, 6) feature runs of every recording's tracked stretches (two tracked samples each)."""
    out = []
    for rec in recordings:
        w = np.asarray(rec["wrist_tracked"], float)
        ok = np.all(np.isfinite(w), axis=1)
        edges = np.flatnonzero(np.diff(np.concatenate([[0], ok.astype(int), [0]])))
        for a, b in zip(edges[::2], edges[1::2], strict=True):
            if b - a >= 2:
                out.append(_features(w[a:b])[1:])  # (the first sample has no velocity)
    return out


def refine_em(model: HMMModel, recordings: Iterable[Mapping[str, Any]], iterations: int = 5) -> HMMModel:
    """Baum-Welch (EM) on the recordings' tracked wrist alone, no labels, from ``model``: the latent
    states are then what best explains the motion, started from the labelled intentions (the
    paper's "latent human states"; chosen: 5 iterations, where the likelihood has levelled off)."""
    runs = _segments(recordings)
    if not runs:
        raise ConfigError("refine_em: no tracked wrist in the recordings")
    m = model
    for _ in range(iterations):
        k = N_GOALS
        s0 = np.zeros(k)
        s1 = np.zeros((k, 6))
        n_k = np.zeros(k)
        xi = np.zeros((k, k))
        gammas = []
        for x in runs:
            d = x[:, None, :] - m.means[None]
            log_b = -0.5 * (np.einsum("tki,kij,tkj->tk", d, m._inv, d) + m._logdet)
            b = np.exp(log_b - log_b.max(axis=1, keepdims=True))
            t_len = len(x)
            alpha = np.empty((t_len, k))
            c = np.empty(t_len)
            a = m.start * b[0]
            c[0] = a.sum()
            alpha[0] = a / c[0]
            for t in range(1, t_len):
                a = (alpha[t - 1] @ m.transition) * b[t]
                c[t] = a.sum()
                alpha[t] = a / c[t]
            beta = np.empty((t_len, k))
            beta[-1] = 1.0
            for t in range(t_len - 2, -1, -1):
                beta[t] = (m.transition @ (b[t + 1] * beta[t + 1])) / c[t + 1]
            gamma = alpha * beta
            gamma /= gamma.sum(axis=1, keepdims=True)
            gammas.append((x, gamma))
            s0 += gamma[0]
            n_k += gamma.sum(axis=0)
            s1 += gamma.T @ x
            xi += (alpha[:-1].T @ (b[1:] * beta[1:] / c[1:, None])) * m.transition
        means = s1 / n_k[:, None]
        covs = np.empty((k, 6, 6))
        for j in range(k):
            acc = np.zeros((6, 6))
            for x, gamma in gammas:
                d = x - means[j]
                acc += (gamma[:, j, None] * d).T @ d
            covs[j] = acc / n_k[j] + RIDGE * np.eye(6)
        trans = xi + 1.0  # Laplace, as the labelled estimate
        m = HMMModel(means, covs, trans / trans.sum(axis=1, keepdims=True), (s0 + 1.0) / (s0 + 1.0).sum())
    return m


@LOW_TRACKERS.register("hmm")
class LearnedHMM:
    """The HMM's forward filter as a low-level tracker (the MIF's interface: ``update``, ``reset``,
    ``probabilities``). ``model`` is an :class:`HMMModel` or the path of its JSON file
    (``tracking.low.model``)."""

    def __init__(self, goal_centers: np.ndarray, goal_half_sizes: Any = 0.02, *, rng: Any = None,
                 model: HMMModel | str | Path | None = None, **params: Any) -> None:
        if model is None:
            raise ConfigError("tracking.low.kind hmm needs a learned model (expected tracking.low.model: the path "
                              "of a file hit_sim.intention.hmm.learn_hmm(...).save wrote)")
        self.model = model if isinstance(model, HMMModel) else HMMModel.load(model)
        if len(np.asarray(goal_centers)) != N_GOALS:
            raise ConfigError(f"the HMM tracks the {N_GOALS} goals of the work cell (got {len(goal_centers)})")
        self.reset()

    def reset(self) -> None:
        self.probabilities = self.model.start.copy()
        self._last: np.ndarray | None = None

    def update(self, position: np.ndarray) -> np.ndarray:
        x = np.asarray(position, float)
        v = np.zeros(3) if self._last is None else x - self._last
        self._last = x
        log_e = self.model.log_emission(np.concatenate([x, v]))
        prior = self.probabilities @ self.model.transition
        log_p = np.log(np.maximum(prior, 1e-300)) + log_e
        p = np.exp(log_p - log_p.max())
        self.probabilities = p / p.sum()
        return self.probabilities.copy()


@LOW_TRACKERS.register("nearest")
class NearestGoal:
    """Baseline: a softmax of the negative distance from the wrist to each goal's centre."""

    def __init__(self, goal_centers: np.ndarray, goal_half_sizes: Any = 0.02, *, rng: Any = None,
                 **params: Any) -> None:
        self.goals = np.asarray(goal_centers, float)
        self.reset()

    def reset(self) -> None:
        self.probabilities = np.full(len(self.goals), 1.0 / len(self.goals))

    def update(self, position: np.ndarray) -> np.ndarray:
        logits = -np.linalg.norm(self.goals - np.asarray(position, float), axis=1) / NEAREST_SCALE
        p = np.exp(logits - logits.max())
        self.probabilities = p / p.sum()
        return self.probabilities.copy()


__all__ = ["HMMModel", "LearnedHMM", "NearestGoal", "learn_hmm", "refine_em"]
