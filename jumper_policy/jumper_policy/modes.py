"""The controller's operating modes: PASSIVE -> STAND -> POLICY, and DAMPING (latched) from anywhere.

Pure state machine: it knows the time it is given, the measured pose when STAND starts and whether a policy is
ready, and it says yes or no (with the reason) to each request. Numbers match jumper_msgs/ControllerStatus.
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
            if measured_pos is None:
                return Transition(False, "stand needs current joint states (none fresh)")
            pos = np.asarray(measured_pos, dtype=np.float64)
            if pos.shape != self.default_joint_pos.shape or not np.all(np.isfinite(pos)):
                return Transition(False, f"stand needs a finite measured pose of shape {self.default_joint_pos.shape}")
            self._stand_from = pos.copy()
            self._stand_start_s = now_s
        if target == Mode.POLICY:
            if policy_problems:
                return Transition(False, "policy refused: " + "; ".join(policy_problems))
            left = self.stand_remaining_s(now_s)
            if left > 0.0:
                return Transition(False, f"stand-up not finished ({left:.2f} s left)")
        if target == Mode.DAMPING:
            self.damping_reason = "requested"
        self._enter(target, now_s)
        return Transition(True, f"{current.label} -> {target.label}")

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
        return max(0.0, self.stand_duration_s - (now_s - self._stand_start_s))

    def stand_target(self, now_s: float) -> np.ndarray:
        """Linear interpolation from the pose measured on entering STAND to the default pose (then held)."""
        if self.mode != Mode.STAND or self._stand_from is None:
            raise RuntimeError("stand_target outside STAND")
        alpha = min(1.0, max(0.0, (now_s - self._stand_start_s) / self.stand_duration_s))
        return (1.0 - alpha) * self._stand_from + alpha * self.default_joint_pos
