"""A system as a policy on the environment: observation in, :class:`RobotAction` out."""

from __future__ import annotations

from hit_sim import constants as C
from hit_sim.control.modules import Observation, RobotAction
from hit_sim.systems.base import System


class SystemPolicy:
    """Runs a :class:`System` (built-in or a user's) on :class:`hit_sim.env.CellEnv`.

    Each call first tells the system what the environment reported for the last tick (a push
    that ended, pairs newly latched), then asks it for the tick's command.

    Args:
        system: the system.
        dt: the tick period it integrates over [s] (1 / 30 Hz).
    """

    def __init__(self, system: System, dt: float = 1.0 / C.TRACKING_HZ) -> None:
        self.system = system
        self.dt = dt
        self._n_assembled = 0

    def __call__(self, obs: Observation) -> RobotAction:
        s = self.system
        if obs.push is not None:
            s.end_push(obs.push.t, obs.push.tcp_z, obs.push.force_reached)
        n = sum(obs.assembled)
        if n > self._n_assembled:  # a pair latched: tell the robot
            for i, done in enumerate(obs.assembled):
                if done:
                    s.mark_assembled(i)
            self._n_assembled = n
        cmd = s.step(obs, self.dt)
        return RobotAction(cmd, s.mode, s.busy)


__all__ = ["SystemPolicy"]
