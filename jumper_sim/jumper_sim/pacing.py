"""Real-time pacing of sim_node's physics loop (pure: the node passes in the wall clock and the sim clock).

The sim runs at real_time_factor times the wall clock when the machine keeps up. When it falls behind (a stall: a
busy CPU, the GIL, a slow heightmap), it gives the lost time up instead of stepping back-to-back until it has
caught up: a burst of sim time reaches a use_sim_time controller as latency. At 2 ms steps, 30 ms of catch-up
took ~2 ms of wall time, too little for the controller to see the state and answer, so some of its commands came
10-30 ms of sim time late and some control periods lasted 0 ms and others 50 ms. A machine that cannot keep up
shows it as a real-time factor below 1 instead. Gazebo paces the same way.
"""

from __future__ import annotations

import dataclasses


@dataclasses.dataclass
class RealtimePacer:
    """real_time_factor: sim s per wall s; max_lag_s: wall s the sim may fall behind before the pacing restarts.

    restart(wall_s, sim_s) sets the reference (at start, after a pause); wait_s(wall_s, sim_s) after each physics
    step says how long to sleep (0 when behind) and restarts the reference when behind by more than max_lag_s.
    """

    real_time_factor: float
    max_lag_s: float
    lag_resets: int = 0  # stalls after which the pacing restarted
    _wall_ref_s: float = 0.0
    _sim_ref_s: float = 0.0

    def __post_init__(self) -> None:
        if not self.real_time_factor > 0.0:
            raise ValueError(f"real_time_factor must be > 0, got {self.real_time_factor}")
        if not self.max_lag_s >= 0.0:
            raise ValueError(f"max_lag_s must be >= 0, got {self.max_lag_s}")

    def restart(self, wall_s: float, sim_s: float) -> None:
        self._wall_ref_s, self._sim_ref_s = wall_s, sim_s

    def wait_s(self, wall_s: float, sim_s: float) -> float:
        ahead = self._wall_ref_s + (sim_s - self._sim_ref_s) / self.real_time_factor - wall_s
        if ahead > 0.0:
            return ahead
        if -ahead > self.max_lag_s:
            self.restart(wall_s, sim_s)
            self.lag_resets += 1
        return 0.0
