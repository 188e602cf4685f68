"""The controller's operating modes: PASSIVE -> STAND -> POLICY, and DAMPING (latched) from anywhere.

Pure state machine: it knows the time it is given, the measured pose when STAND starts and whether a policy is
ready, and it says yes or no (with the reason) to each request. Numbers match jumper_msgs/ControllerStatus.
A robot that was moved (a simulator reset) restarts STAND with its start pose still unknown (restart_stand); the
stand-up begins when the first pose measured after the move is given (start_pending_stand).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Sequence

import numpy as np


class Mode(enum.IntEnum):
    PASSIVE = 0  # damping only (kp = 0): commands never depend on sensors
    STAND = 1  # PD from the measured pose to the default pose, interpolated over stand_duration_s
    POLICY = 2
    DAMPING = 3  # latched on a trip, an e-stop or a request; left only by reset()

    @property
    def label(self) -> str:
        return self.name.lower()

    @classmethod
    def parse(cls, text: str) -> Mode:
        try:
            return cls[text.strip().upper()]
        except KeyError:
            raise ValueError(f"unknown mode {text!r} (allowed: {[m.label for m in cls]})") from None


# Requests the machine accepts; DAMPING is reachable from every mode, and leaves only through reset().
ALLOWED = {
    Mode.PASSIVE: {Mode.STAND, Mode.DAMPING},
    Mode.STAND: {Mode.PASSIVE, Mode.POLICY, Mode.DAMPING},
    Mode.POLICY: {Mode.PASSIVE, Mode.STAND, Mode.DAMPING},
    Mode.DAMPING: set(),
}


@dataclass(frozen=True)
class Transition:
    ok: bool
    message: str


class ModeMachine:
    def __init__(self, default_joint_pos: Sequence[float], stand_duration_s: float) -> None:
        if not stand_duration_s > 0.0:
            raise ValueError(f"stand_duration_s must be > 0, got {stand_duration_s!r}")
        self.default_joint_pos = np.asarray(default_joint_pos, dtype=np.float64)
        self.stand_duration_s = float(stand_duration_s)
        self.mode = Mode.PASSIVE
        self.since_s = 0.0
        self.damping_reason = ""
        self._stand_from: np.ndarray | None = None
        self._stand_start_s = 0.0

    def _enter(self, mode: Mode, now_s: float) -> None:
        self.mode = mode
        self.since_s = now_s

    def request(
        self,
        target: Mode,
        now_s: float,
        *,
        measured_pos: np.ndarray | None = None,
        policy_problems: Sequence[str] = (),
    ) -> Transition:
        """Ask for `target`. STAND needs a fresh measured pose; POLICY needs a finished stand and no policy problems."""
        current = self.mode
        if target == current:
            return Transition(True, f"already in {current.label}")
        if current == Mode.DAMPING:
            return Transition(False, f"damping is latched ({self.damping_reason}); reset first")
        if target not in ALLOWED[current]:
            hint = " (stand first)" if target == Mode.POLICY else ""
            return Transition(False, f"{current.label} -> {target.label} is not allowed{hint}")
        if target == Mode.STAND:
            refused = self._stand_from_pose(measured_pos, now_s)
            if refused:
                return refused
        if target == Mode.POLICY:
            if policy_problems:
                return Transition(False, "policy refused: " + "; ".join(policy_problems))
            if self.stand_pending:
                return Transition(False, "stand-up not started (waiting for the first joint state after the reset)")
            left = self.stand_remaining_s(now_s)
            if left > 0.0:
                return Transition(False, f"stand-up not finished ({left:.2f} s left)")
        if target == Mode.DAMPING:
            self.damping_reason = "requested"
        self._enter(target, now_s)
        return Transition(True, f"{current.label} -> {target.label}")

    def _stand_from_pose(self, measured_pos: np.ndarray | None, now_s: float) -> Transition | None:
        """Anchor the stand-up at measured_pos from now_s; a refusal if the pose is missing or unusable."""
        if measured_pos is None:
            return Transition(False, "stand needs current joint states (none fresh)")
        pos = np.asarray(measured_pos, dtype=np.float64)
        if pos.shape != self.default_joint_pos.shape or not np.all(np.isfinite(pos)):
            return Transition(False, f"stand needs a finite measured pose of shape {self.default_joint_pos.shape}")
        self._stand_from = pos.copy()
        self._stand_start_s = now_s
        return None

    def restart_stand(self, now_s: float) -> Transition:
        """STAND again, from STAND or POLICY, with no start pose yet: the robot was moved (a simulator reset).

        The pose measured before the move is not where the robot is now, so nothing of the old stand-up is kept:
        stand_target is undefined and POLICY refused until start_pending_stand gives the first pose measured after
        the move, and the stand-up's stand_duration_s counts from then.
        """
        if self.mode not in (Mode.STAND, Mode.POLICY):
            return Transition(False, f"restart_stand leaves stand or policy only; mode is {self.mode.label}")
        previous = self.mode
        self._stand_from = None
        self._enter(Mode.STAND, now_s)
        return Transition(True, f"{previous.label} -> stand (from the first joint state after the reset)")

    def start_pending_stand(self, measured_pos: np.ndarray, now_s: float) -> Transition:
        """Begin the stand-up restart_stand left waiting, from measured_pos (measured after the move) at now_s."""
        if not self.stand_pending:
            return Transition(False, "no stand-up is waiting for its start pose")
        refused = self._stand_from_pose(measured_pos, now_s)
        if refused:
            return refused
        return Transition(True, "stand-up starts from the first joint state after the reset")

    @property
    def stand_pending(self) -> bool:
        """In STAND, waiting for its start pose (see restart_stand)."""
        return self.mode == Mode.STAND and self._stand_from is None

    def trip(self, reason: str, now_s: float) -> Transition:
        """A safety trip: DAMPING from any mode, latched. A trip while damping keeps the first reason."""
        if self.mode == Mode.DAMPING:
            return Transition(True, f"already damping ({self.damping_reason})")
        previous = self.mode
        self.damping_reason = reason
        self._enter(Mode.DAMPING, now_s)
        return Transition(True, f"{previous.label} -> damping: {reason}")

    def reset(self, now_s: float) -> Transition:
        """The explicit reset, the only way out of DAMPING (to PASSIVE)."""
        if self.mode != Mode.DAMPING:
            return Transition(False, f"reset only leaves damping; mode is {self.mode.label}")
        self.damping_reason = ""
        self._enter(Mode.PASSIVE, now_s)
        return Transition(True, "damping -> passive (reset)")

    def stand_remaining_s(self, now_s: float) -> float:
        if self.mode != Mode.STAND:
            return float("inf")
        if self._stand_from is None:
            return self.stand_duration_s  # not started: all of it is still ahead
        return max(0.0, self.stand_duration_s - (now_s - self._stand_start_s))

    def stand_target(self, now_s: float) -> np.ndarray:
        """Linear interpolation from the pose measured on entering STAND to the default pose (then held)."""
        if self.mode != Mode.STAND or self._stand_from is None:
            raise RuntimeError("stand_target outside STAND or before its start pose")
        alpha = min(1.0, max(0.0, (now_s - self._stand_start_s) / self.stand_duration_s))
        return (1.0 - alpha) * self._stand_from + alpha * self.default_joint_pos
