"""The safety supervisor: checks that do not trust the policy. Pure code; every trip carries its reason.

It never decides what the robot does next by itself: a check returns a Trip (or None), and the caller (the node)
hands it to the mode machine, which latches DAMPING. Command limiting returns a clamped copy and counts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np

from jumper_policy.contract import SafetyEnvelope


@dataclass(frozen=True)
class SupervisorConfig:
    stale_joint_periods: float = 3.0  # joint states older than this many control periods are stale
    stale_imu_periods: float = 3.0
    stale_heightmap_s: float = 0.2  # heightmaps come slower than the control rate: their own threshold
    stale_odom_s: float = 0.2
    quat_norm_tolerance: float = 0.05  # an IMU quaternion further than this from unit norm is rejected
    enforce_envelope: bool = True

    def __post_init__(self) -> None:
        for name in ("stale_joint_periods", "stale_imu_periods", "stale_heightmap_s", "stale_odom_s", "quat_norm_tolerance"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"supervisor.{name} must be > 0, got {getattr(self, name)!r}")


@dataclass(frozen=True)
class Trip:
    check: str  # stale | non_finite | envelope | estop | input
    reason: str

    def __str__(self) -> str:
        return f"{self.check}: {self.reason}"


@dataclass(frozen=True)
class JointLimits:
    joint_names: tuple[str, ...]
    lower_rad: np.ndarray
    upper_rad: np.ndarray
    torque_nm: np.ndarray

    def __post_init__(self) -> None:
        n = len(self.joint_names)
        for name in ("lower_rad", "upper_rad", "torque_nm"):
            arr = np.asarray(getattr(self, name), dtype=np.float64)
            if arr.shape != (n,):
                raise ValueError(f"joint limits: {name} has shape {arr.shape}, expected ({n},)")
            object.__setattr__(self, name, arr)
        if np.any(self.lower_rad >= self.upper_rad):
            raise ValueError("joint limits: every lower limit must be below its upper limit")
        if np.any(self.torque_nm <= 0.0):
            raise ValueError("joint limits: torque limits must be > 0")


def roll_pitch_from_gravity(gravity_b: np.ndarray) -> tuple[float, float]:
    """roll = asin(|g.y|), pitch = atan2(g.x, -g.z): see SafetyEnvelope."""
    gx, gy, gz = (float(v) for v in gravity_b)
    norm = max(math.sqrt(gx * gx + gy * gy + gz * gz), 1e-12)
    return math.asin(min(1.0, abs(gy) / norm)), math.atan2(gx, -gz)


@dataclass
class CommandLimitResult:
    position: np.ndarray
    n_position_clamped: int
    n_torque_clamped: int


class Supervisor:
    def __init__(self, config: SupervisorConfig, limits: JointLimits) -> None:
        self.config = config
        self.limits = limits
        self._estop_source: str | None = None
        self.trip_count = 0
        self.last_trip: Trip | None = None
        self.position_clamp_count = 0  # joints clamped to their range, summed over ticks
        self.torque_clamp_count = 0  # joints whose predicted PD torque was clamped, summed over ticks

    # -- bookkeeping -------------------------------------------------------------------------------------------
    def record(self, trip: Trip) -> Trip:
        self.trip_count += 1
        self.last_trip = trip
        return trip

    # -- e-stop ------------------------------------------------------------------------------------------------
    def trigger_estop(self, source: str) -> Trip:
        """Latch the e-stop; it stays asserted until reset(), whatever the e-stop topic says afterwards."""
        if self._estop_source is None:
            self._estop_source = source
        return Trip("estop", f"e-stop from {source}")

    @property
    def estop_latched(self) -> bool:
        return self._estop_source is not None

    def reset(self) -> None:
        self._estop_source = None

    # -- checks ------------------------------------------------------------------------------------------------
    def check_stale(
        self, now_s: float, last_rx_s: Mapping[str, float | None], needed: Sequence[str], control_period_s: float
    ) -> Trip | None:
        """Stale or never-received inputs among `needed` (keys joint_states, imu, height_body, height_foot, odom)."""
        limits = {
            "joint_states": self.config.stale_joint_periods * control_period_s,
            "imu": self.config.stale_imu_periods * control_period_s,
            "height_body": self.config.stale_heightmap_s,
            "height_foot": self.config.stale_heightmap_s,
            "odom": self.config.stale_odom_s,
        }
        stale = []
        for source in needed:
            t = last_rx_s.get(source)
            if t is None:
                stale.append(f"{source} never received")
            elif now_s - t > limits[source]:
                stale.append(f"{source} {1e3 * (now_s - t):.1f} ms old (limit {1e3 * limits[source]:.1f} ms)")
        return Trip("stale", ", ".join(stale)) if stale else None

    @staticmethod
    def check_finite(what: str, values: np.ndarray) -> Trip | None:
        values = np.asarray(values)
        # one float64 reduction is NaN/Inf exactly when an entry is (finite float32 values cannot overflow it)
        if math.isfinite(float(np.add.reduce(values, axis=None, dtype=np.float64))):
            return None
        bad = np.flatnonzero(~np.isfinite(values.reshape(-1)))
        return Trip("non_finite", f"{what} has {bad.size} NaN/Inf entries (first at index {int(bad[0])})")

    def check_envelope(self, envelope: SafetyEnvelope, gravity_b: np.ndarray, base_height_m: float | None) -> Trip | None:
        if not self.config.enforce_envelope:
            return None
        roll, pitch = roll_pitch_from_gravity(gravity_b)
        out = []
        if roll > envelope.max_roll_rad:
            out.append(f"roll {math.degrees(roll):.1f} deg > {math.degrees(envelope.max_roll_rad):.1f} deg")
        if not (envelope.min_pitch_rad <= pitch <= envelope.max_pitch_rad):
            out.append(
                f"pitch {math.degrees(pitch):.1f} deg outside [{math.degrees(envelope.min_pitch_rad):.1f}, "
                f"{math.degrees(envelope.max_pitch_rad):.1f}] deg"
            )
        if base_height_m is not None and not (envelope.min_base_height_m <= base_height_m <= envelope.max_base_height_m):
            out.append(
                f"base height {base_height_m:.3f} m outside [{envelope.min_base_height_m}, {envelope.max_base_height_m}] m"
            )
        return Trip("envelope", ", ".join(out)) if out else None

    # -- command limiting ----------------------------------------------------------------------------------------
    def limit_command(
        self, q_target: np.ndarray, q: np.ndarray, dq: np.ndarray, kp: np.ndarray, kd: np.ndarray
    ) -> CommandLimitResult:
        """Clamp targets to the joint range widened by the motor's reach (torque limit / kp), then move them so the
        predicted PD torque stays within the motor limit.

        The widening: a target past a joint's range is how a PD policy presses the joint against its stop, as it
        learnt to in the trainer (MuJoCo stops the joint, the PD torque grows up to the motor limit). At the stop a
        target limit/kp beyond it asks for exactly the motor limit, so nothing farther is ever useful. Clamping at
        the range itself took the press away: the stage-2 policy fell in every `jumper-train sim2sim` start on flat
        ground (it held 10 s in all of them without that clamp). With kp = 0 the range applies as it is.

        Predicted torque with zero velocity target: tau = kp (q* - q) - kd dq. Where |tau| > limit and kp > 0 the
        target becomes q* = q + (clip(tau) + kd dq) / kp, the target the motor could actually follow.
        """
        lim = self.limits
        reach = np.where(kp > 0.0, lim.torque_nm / np.where(kp > 0.0, kp, 1.0), 0.0)
        target = np.minimum(np.maximum(q_target, lim.lower_rad - reach), lim.upper_rad + reach)
        n_pos = int(np.count_nonzero(target != q_target))
        tau = kp * (target - q) - kd * dq
        over = np.abs(tau) > lim.torque_nm
        n_tau = 0
        if over.any():  # rare: keep the common case to a few array operations
            over &= kp > 0.0
            n_tau = int(np.count_nonzero(over))
        if n_tau:
            tau_ok = np.minimum(np.maximum(tau, -lim.torque_nm), lim.torque_nm)
            target = np.where(over, q + (tau_ok + kd * dq) / np.where(kp > 0.0, kp, 1.0), target)
        self.position_clamp_count += n_pos
        self.torque_clamp_count += n_tau
        return CommandLimitResult(target, n_pos, n_tau)
