"""Supervising the parts after the last placement: the person watches for a part that a push left
unassembled or knocked out of alignment (or that the robot has not come for), re-aligns it,
guides the robot to it where the system lets them, and gives up on a part after its adjustments
or on all of them when the robot never comes."""

from __future__ import annotations

from collections.abc import Generator

from hit_sim import constants as C
from hit_sim.cell.insertion import PartState
from hit_sim.human.routine.fetch import WATCH_INTERVAL

UNNOTICED_WAIT = 0.5  # share of patience the human waits for the robot to come to an aligned part (chosen:
# half of what the person waits for the robot to clear, since here it has not even started)
IDLE_PATIENCE = 2.0  # with nothing to fix, the human waits this many times its patience, then gives up
# (chosen: twice the wait for one part, for a robot that has stopped coming at all)


class Supervise:
    """The person's supervision of the parts (a mixin of :class:`hit_sim.human.agent.HumanAgent`)."""

    def _supervise(self) -> Generator[None, None, None]:
        """After the last placement: fix failed parts until all are assembled or the human gives up."""
        idle_since = self._t
        while True:
            ins = self.insertion
            open_parts = [i for i in range(C.NUM_PARTS)
                          if ins.state[i] != PartState.ASSEMBLED and i not in self.state.gave_up]
            if not open_parts:
                return
            i = self._needs_attention()
            if i is None:
                if self._t - idle_since > IDLE_PATIENCE * self.subject.patience:
                    for j in open_parts:  # the robot never came: the human stops waiting
                        self._give_up(j)
                    return
                self._sync()
                yield from self._hold(WATCH_INTERVAL)
                continue
            self.pushes_seen[i] = self._push_counts()[i]
            if self.adjustments[i] >= self.max_adjustments:
                self._give_up(i)
                continue
            self.adjustments[i] += 1
            if not (yield from self._align(i, carried=False)):
                self.adjustments[i] -= 1  # nothing to fix after all
                yield from self._back_to_rest()
                continue
            if self.guidance in ("recovery", "always"):
                yield from self._guide(i, push=self.guidance == "always")
            yield from self._back_to_rest()
            idle_since = self._t

    def _needs_attention(self) -> int | None:
        """A part the human should fix: pushed but not assembled, or knocked off its seat."""
        ins = self.insertion
        pushes = self._push_counts()
        for part in self.sequence:
            i = part - 1
            if i in self.state.gave_up or ins.state[i] != PartState.PLACED:
                continue
            if pushes[i] > self.pushes_seen[i] or not ins.is_seated(self._data, i):
                return i
            # The robot has not come for an aligned part: the human aligns it again, so that the
            # robot notices (the paper's "adjustments").
            if self.robot.idle and self._t - self.placed_at[i] > UNNOTICED_WAIT * self.subject.patience:
                return i
        return None

    def _push_counts(self) -> list[int]:
        """Pushes that reached each part so far (the human sees them land)."""
        pushes = [0] * C.NUM_PARTS
        for ev in self.insertion.events:
            pushes[ev.part] += 1
        return pushes

    def _give_up(self, i: int) -> None:
        self.state.gave_up.add(i)
        self.events.record(self._t, "give_up", i)


__all__ = ["Supervise"]
