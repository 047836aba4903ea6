"""The two-level tracker of the closed loop (paper §III-B use case, §IV-C, §IV-D).

Low level (30 Hz): MIF over the four part regions and the preparation area.
High level (5 Hz): Bayes filter over coexistence (CE) and cooperation (CO); its
likelihood is Eq. 7 with Gaussian-ILM likelihoods (Eq. 12) of the five regions and of
failure recovery (FR, a ball around the robot's TCP), and the conditional of Eq. 11:

    P(FR | CO) = 1,  P(i | CO) = 0,  P(FR | CE) = 0,
    P(i | CE) = P_MIF(i) / sum_j P_MIF(j)   for i in the five CE intentions.

Choice: the preparation area belongs to CE (picking up a part is coexistence work),
so the normalisation runs over the 4 parts *and* the prep area; the paper's Eq. 11 has
no prep intention and normalises over the 4 parts.

Eq. 7 needs P(g^1_{t+T_p} | x_{1:t}, CE): the MIF's probabilities propagated over one
high-level period with Eq. 2 (``alpha_low``, over the five CE intentions), i.e. Eq. 1 at
the low level. This also keeps every CE intention in the mixture while the MIF lags
behind a new reach, so the first samples of a reach toward a part are not mistaken for
a reach toward the robot.

The combined low-level posterior over ``LOW_LABELS`` is Eq. 8: P(i) = P(i | CE) P(CE)
for the five CE intentions and P(FR) = P(CO), with P(i | CE) the MIF's *current*
probabilities (they already include the newest wrist samples, so no propagation).
It is refreshed at 30 Hz with the latest high-level posterior.
"""

from __future__ import annotations

import numpy as np

from hit_sim.config import HighTrackerConfig, LowTrackerConfig
from hit_sim.constants import (
    COEXISTENCE_MODE,
    COOPERATION_MODE,
    FAILURE_RECOVERY_LABEL,
    HIGH_LABELS,
    LOW_LABELS,
    MIF_LABELS,
    TRACKING_HZ,
)
from hit_sim.errors import ConfigError
from hit_sim.intention._checks import (
    as_distribution,
    as_half_sizes,
    as_points,
    as_position,
    check_range,
)
from hit_sim.intention.gilm import GaussianILM
from hit_sim.intention.hierarchy import HierarchicalTracker, Level
from hit_sim.intention.mif import MutableIntentionFilter
from hit_sim.intention.transition import transition_matrix

# The label orders (hit_sim.constants): LOW_LABELS of ``low_posterior``, HIGH_LABELS of
# ``high_posterior``, MIF_LABELS of ``goal_centers``.
FR_INDEX = FAILURE_RECOVERY_LABEL
CE, CO = COEXISTENCE_MODE, COOPERATION_MODE

__all__ = ["HIGH_LABELS", "LOW_LABELS", "MIF_LABELS", "TwoLevelTracker", "low_tracker_params"]


def low_tracker_params(cfg: LowTrackerConfig) -> dict[str, float | int]:
    """The keyword parameters a low-level tracker receives from ``tracking.low`` (the MIF's)."""
    return {"mutation_prob": cfg.mutation_prob, "particles_per_intention": cfg.particles_per_intention,
            "window": cfg.window, "update_every": cfg.update_every, "tau": cfg.tau}


class TwoLevelTracker:
    """Two-level Hierarchical Intention Tracker: MIF at 30 Hz, CE/CO at 5 Hz.

    Its parameters are the scenario's tracker sections, defaults included.

    Args:
        goal_centers: (5, 3) centres of part regions 1..4 and the prep area, world [m].
        goal_half_sizes: their half sizes [m]: scalar, (3,) or (5, 3); ``None`` uses
            ``low.goal_half_size`` (0.05 m where that is null too). Used for the MIF's goal samples and the Gaussian ILM's boxes.
        low: ``tracking.low``: the low-level tracker's parameters; ``low.kind`` must be ``"mif"``
            unless ``low_cls`` is given.
        high: ``tracking.high``: ``alpha_low``, ``alpha_high`` (Eq. 2 of the two levels), the
            Gaussian ILM's ``sigma`` [m] per 30 Hz sample and ``min_speed`` [m/s] (the floor on
            its average speed d̃, see GaussianILM.min_step), the failure-recovery ball's
            ``fr_radius`` [m] around the gripper point passed as ``tcp_pos`` (the cell passes the Hand-E
            housing's centre) and the high level's ``rate_hz``.
        rng: generator for the MIF; ``np.random.default_rng(0)`` when None.
        low_rate_hz: wrist sample rate [Hz]. The high level scores the last
            T_p = round(low_rate_hz / high.rate_hz) transitions.
        high_prior: (2,) initial P(CE), P(CO); uniform when None.
        low_cls: the low-level tracker's class (default :class:`MutableIntentionFilter`), the
            class ``low.kind`` names (resolved by the caller through
            ``hit_sim.registry.LOW_TRACKERS``). A user's class takes the MIF's place: it is built as
            ``low_cls(goal_centers, goal_half_sizes, rng=rng, <the MIF parameters of low>)`` and
            must offer ``update``, ``reset`` and ``probabilities`` as the MIF does.
    """

    def __init__(
        self,
        goal_centers: np.ndarray,
        goal_half_sizes: float | np.ndarray | None = None,
        *,
        low: LowTrackerConfig = LowTrackerConfig(),  # noqa: B008 - frozen dataclass
        high: HighTrackerConfig = HighTrackerConfig(),  # noqa: B008 - frozen dataclass
        rng: np.random.Generator | None = None,
        low_rate_hz: float = TRACKING_HZ,
        high_prior: np.ndarray | None = None,
        low_cls: type | None = None,
    ) -> None:
        if low_cls is None and low.kind != "mif":
            raise ConfigError(f"TwoLevelTracker needs tracking.low.kind = 'mif' or its class, got {low.kind!r}")
        centers = as_points(goal_centers, "goal_centers", n=len(MIF_LABELS))
        if goal_half_sizes is None:  # the scenario's size; a null one leaves the regions' own to the caller
            goal_half_sizes = 0.05 if low.goal_half_size is None else low.goal_half_size
        halfs = as_half_sizes(goal_half_sizes,
                              "goal_half_sizes", len(MIF_LABELS))
        rate_hz = check_range(high.rate_hz, "rate_hz", 1e-6, np.inf)
        low_rate_hz = check_range(low_rate_hz, "low_rate_hz", rate_hz, np.inf)
        self.period_ticks = max(1, int(round(low_rate_hz / rate_hz)))
        extra: dict[str, object] = {}
        if low.model is not None:  # a learned tracker's model (tracking.low.kind hmm)
            extra["model"] = low.model
        if low.transition != "uniform":  # a learned task prior: the MIF's time-varying transition
            if low_cls is not None and low_cls is not MutableIntentionFilter:
                raise ConfigError(f"tracking.low.transition: a learned task prior needs the MIF (got tracking.low.kind "
                                  f"{low.kind!r})")
            from hit_sim.intention.prior import TaskPrior

            extra["transition"] = TaskPrior.load(low.transition)
        self.mif = (MutableIntentionFilter if low_cls is None else low_cls)(
            centers, halfs, rng=rng, **low_tracker_params(low), **extra)
        self.gilm = GaussianILM(centers, halfs, sigma=high.sigma, fr_radius=high.fr_radius,
                                min_step=high.min_speed / low_rate_hz, n_predict=self.period_ticks)
        self.alpha_low = check_range(high.alpha_low, "alpha_low", 0.0, 1.0)
        self.alpha_high = check_range(high.alpha_high, "alpha_high", 0.0, 1.0)
        self._low_transition = transition_matrix(len(MIF_LABELS), self.alpha_low)
        prior = None if high_prior is None else as_distribution(high_prior, "high_prior", 2)
        self.hierarchy = HierarchicalTracker([
            Level(LOW_LABELS, self.alpha_low, conditional=None, update_conditional=False),
            Level(HIGH_LABELS, self.alpha_high, prior=prior),
        ])
        self.history_len = max(low.window + 1, self.period_ticks + 1)
        self.reset()

    @classmethod
    def from_config(cls, low_cfg: LowTrackerConfig, high_cfg: HighTrackerConfig,
                    goal_centers: np.ndarray, goal_half_sizes: float | np.ndarray | None,
                    rng: np.random.Generator | None, *, low_cls: type | None = None) -> TwoLevelTracker:
        """``TwoLevelTracker(goal_centers, goal_half_sizes, low=low_cfg, high=high_cfg, rng=rng,
        low_cls=low_cls)``."""
        return cls(goal_centers, goal_half_sizes, low=low_cfg, high=high_cfg, rng=rng, low_cls=low_cls)

    @property
    def mif_probabilities(self) -> np.ndarray:
        """(5,) MIF probabilities over ``MIF_LABELS``."""
        return self.mif.probabilities

    @property
    def low_posterior(self) -> np.ndarray:
        """(6,) combined low-level posterior over ``LOW_LABELS`` (Eq. 8)."""
        return self._low.copy()

    @property
    def high_posterior(self) -> np.ndarray:
        """(2,) posterior over ``HIGH_LABELS``."""
        return self.hierarchy.top_posterior

    def set_task_state(self, assembled: tuple[bool, ...]) -> None:
        """The pairs assembled now, for a low-level tracker with a learned transition (others ignore it)."""
        setter = getattr(self.mif, "set_task_state", None)
        if setter is not None:
            setter(assembled)

    def reset(self) -> None:
        """Forget everything: MIF, hierarchy and the internal wrist history."""
        self.mif.reset()
        self.hierarchy.reset()
        self._history = np.zeros((self.history_len, 3))
        self._tcp_history = np.zeros((self.history_len, 3))
        self._count = 0
        self._low = self._combine()

    def conditional(self, predicted: bool = False) -> np.ndarray:
        """(6, 2) Eq. 11 conditional P(g^1 | x, g^2) from the current MIF probabilities.

        With ``predicted=True`` the CE column is first propagated over one high-level
        period with Eq. 2 (alpha_low, over the five CE intentions), i.e. Eq. 1 at the low
        level: P(g^1_{t+T_p} | x_{1:t}, CE). That is the conditional Eq. 7 needs.
        """
        c = np.zeros((len(LOW_LABELS), len(HIGH_LABELS)))
        p = self.mif.probabilities
        if predicted:
            p = p @ self._low_transition
        c[:FR_INDEX, CE] = p / p.sum()
        c[FR_INDEX, CO] = 1.0
        return c

    def update_low(self, wrist_pos: np.ndarray) -> np.ndarray:
        """Feed one tracked wrist position (3,) [m] to the MIF; returns its (5,) probabilities.

        Also refreshes ``low_posterior`` with the latest high-level posterior.
        """
        p = self.mif.update(wrist_pos)
        self._low = self._combine()
        return p

    def update_high(self, wrist_history: np.ndarray, tcp_pos: np.ndarray) -> np.ndarray:
        """One 5 Hz high-level step; returns the (2,) posterior over ``HIGH_LABELS``.

        Args:
            wrist_history: (T, 3) most recent tracked wrist positions [m] at the low rate,
                oldest first, T >= T_p + 1; d̃ of Eq. 12 is averaged over all of it.
            tcp_pos: TCP position [m], (3,) now or (T, 3) aligned with the history.
        """
        ll = self.gilm.log_likelihood(wrist_history, tcp_pos)
        self.hierarchy.step(log_likelihood=ll, conditionals={0: self.conditional(predicted=True)})
        self._low = self._combine()
        return self.high_posterior

    def step(self, wrist_pos: np.ndarray, tcp_pos: np.ndarray) -> np.ndarray:
        """One 30 Hz tick: ``update_low`` every call, ``update_high`` every T_p calls
        (once the internal history of ``history_len`` samples is full). Returns
        ``low_posterior`` (6,)."""
        x = as_position(wrist_pos, "wrist_pos")
        tcp = as_position(tcp_pos, "tcp_pos")
        self._history[:-1] = self._history[1:]
        self._history[-1] = x
        self._tcp_history[:-1] = self._tcp_history[1:]
        self._tcp_history[-1] = tcp
        self._count += 1
        self.update_low(x)
        if self._count >= self.history_len and (self._count - self.history_len) % self.period_ticks == 0:
            self.update_high(self._history, self._tcp_history)  # read only, no copies needed
        return self.low_posterior

    def _combine(self) -> np.ndarray:
        """Eq. 8: sum over g^2 of P(g^1 | x, g^2) P(g^2 | x).

        With Eq. 11's conditional (see :meth:`conditional`) this is the MIF's distribution
        scaled by P(CE), and P(CO) on failure recovery; written out, since it runs at 30 Hz.
        """
        p = self.mif.probabilities.tolist()  # five numbers: floats, in numpy's order of operations
        high = self.hierarchy.top_posterior.tolist()
        total = 0.0
        for x in p:
            total += x
        scale = high[CE] / total
        return np.array([x * scale for x in p] + [high[CO]])
