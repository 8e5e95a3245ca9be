"""Pacing the simulation to a target real-time factor (ROS-free).

The simulator never runs ahead of the wall clock: after each physics step it sleeps until the
wall time the step's sim time is due at (sim time / factor after the reference). A machine that
cannot keep up falls behind; once the lag passes `slack` s the pacer drops it (a new reference
now) rather than racing to catch up later, and counts it: `falls_behind` times, `behind_s` wall
seconds dropped in all. The simulator reports both in /diagnostics (docs/simulation.md).
"""
from __future__ import annotations

import time
from typing import Callable


class Pacer:
    """Args: rtf: target sim seconds per wall second (0 or less: as fast as possible, no pacing);
    slack: s of lag tolerated before it is dropped; clock, sleep: the wall clock (for tests)."""

    def __init__(self, rtf: float, slack: float = 0.5, clock: Callable[[], float] = time.monotonic,
                 sleep: Callable[[float], None] = time.sleep):
        self.rtf, self.slack = float(rtf), float(slack)
        self._clock, self._sleep = clock, sleep
        self.falls_behind = 0
        self.behind_s = 0.0
        self._wall0 = self._sim0 = None

    def reset(self, sim_t: float) -> None:
        """Make now the reference for sim time `sim_t`."""
        self._wall0, self._sim0 = self._clock(), float(sim_t)

    def tick(self, sim_t: float) -> float:
        """After a step to `sim_t`: sleep while ahead; returns the lag (s, > 0 behind)."""
        if self.rtf <= 0:
            return 0.0
        if self._wall0 is None:
            self.reset(sim_t)
            return 0.0
        ahead = (sim_t - self._sim0) / self.rtf - (self._clock() - self._wall0)
        if ahead > 0:
            self._sleep(ahead)
            return 0.0
        if -ahead > self.slack:
            self.falls_behind += 1
            self.behind_s += -ahead
            self.reset(sim_t)
        return -ahead
