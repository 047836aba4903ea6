"""Intention tracking (paper §III, §IV-C, §IV-D); numpy and numba, no MuJoCo.

- ``transition_matrix`` (Eq. 2), ``BayesFilter`` (Eqs. 1, 3), ``PredictionModel`` (Eqs. 4-6);
- ``MutableIntentionFilter``: the low-level particle filter with the ILM (registered as
  the low-level tracker ``mif``);
- ``GaussianILM``: Eq. 12 likelihoods, including the moving failure-recovery goal;
- ``HierarchicalTracker`` (Eqs. 7-11, any number of levels);
- ``TwoLevelTracker``: the closed loop's instance (parts + prep / CE, CO).
"""

from __future__ import annotations

from hit_sim.intention.bayes import BayesFilter, PeriodicBayesTracker, PredictionModel
from hit_sim.intention.gilm import GaussianILM
from hit_sim.intention.hierarchy import HierarchicalTracker, Level
from hit_sim.intention.mif import MutableIntentionFilter
from hit_sim.intention.transition import transition_matrix
from hit_sim.intention.two_level import HIGH_LABELS, LOW_LABELS, MIF_LABELS, TwoLevelTracker

__all__ = [
    "HIGH_LABELS",
    "LOW_LABELS",
    "MIF_LABELS",
    "BayesFilter",
    "GaussianILM",
    "HierarchicalTracker",
    "Level",
    "MutableIntentionFilter",
    "PeriodicBayesTracker",
    "PredictionModel",
    "TwoLevelTracker",
    "transition_matrix",
]
