"""BatchedSim: N Go2 simulations stepped on native threads, no Python per substep (what the trainer uses).

Built on `mujoco.batch.Batch` (MuJoCo 4): one state row per simulation (qpos, qvel, ctrl, solver warm start, ...),
stepped by a persistent C++ thread pool with the GIL released. We use it rather than `mujoco.rollout` because it
keeps each simulation's full integration state (warm start included) between calls, so a batched run is
bit-identical to a plain mj_step loop (tests/jumper_sim/test_batch.py checks this) and per-env model fields
(domain randomisation, per-env PD gains) come for free; bench/bench_sim.py measures both.

Timing of the readouts, as mj_step leaves mjData: qpos/qvel-derived arrays (base pose and velocity, joint
position and velocity) describe the state after the last substep; sensor-derived arrays (joint torque, foot
positions and forces, IMU) were computed during the last substep, i.e. at the state one physics step earlier.
Contact flags are "any substep": true if the contact existed at any of the `decimation` substeps.
"""

from __future__ import annotations

import math

import mujoco
import mujoco.batch
import numpy as np

from jumper_sim import robot, rotations
from jumper_sim.model import ModelIndex, home_qpos

_STAGE_ACC = mujoco.mjtStage.mjSTAGE_ACC.value
_STAGE_NONE = mujoco.mjtStage.mjSTAGE_NONE.value
_STATE_CTRL = mujoco.mjtState.mjSTATE_CTRL.value


def _slice_if_contiguous(indices: np.ndarray) -> slice | np.ndarray:
    """A slice for an ascending run of indices (numpy assigns through slices ~6x faster than through index arrays)."""
    if indices.size and np.array_equal(indices, np.arange(indices[0], indices[0] + indices.size)):
        return slice(int(indices[0]), int(indices[0]) + indices.size)
    return indices


def _as_batch(value: np.ndarray | float, n: int, name: str, width: int = robot.N_JOINTS) -> np.ndarray:
    """Broadcast a scalar, (width,) or (n, width) input to (n, width) float64, rejecting NaN/Inf."""
    array = np.asarray(value, dtype=np.float64)
    if array.shape != (n, width):
        try:
            array = np.broadcast_to(array, (n, width))
        except ValueError:
            raise ValueError(f"{name}: shape {np.shape(value)} does not broadcast to ({n}, {width})") from None
    if not np.isfinite(array).all():
        raise ValueError(f"{name}: contains NaN or Inf")
    return array


def _imu_site_is_the_base_frame(model: mujoco.MjModel) -> bool:
    """The IMU orientation sensor's site sits on the free-joint body, unrotated: its orientation and gyro are then
    the base's, which qpos and qvel give for the state after a step (sensordata lags one physics step)."""
    sensor = model.sensor(robot.QUAT_SENSOR)
    if int(sensor.objtype[0]) != int(mujoco.mjtObj.mjOBJ_SITE):
        return False
    site = int(sensor.objid[0])
    free = [j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE]
    return (len(free) == 1 and int(model.site_bodyid[site]) == int(model.jnt_bodyid[free[0]])
            and bool(np.allclose(model.site_quat[site], (1.0, 0.0, 0.0, 0.0))))


class BatchedSim:
    """N simulations of one model; `step` holds a joint-target command for `decimation` physics steps.

    Readouts after each step() / set_state(), all numpy arrays of shape (N, ...), computed on first access after a
    call and cached until the next one (treat them as read-only; they are new arrays after every call):
      base_pos_w (N,3), base_quat_wxyz (N,4), base_lin_vel_w (N,3), base_lin_vel_b (N,3), base_ang_vel_b (N,3),
      joint_pos (N,12), joint_vel (N,12) in robot.JOINT_NAMES order, joint_torque (N,12) applied after the clamp,
      foot_pos_w (N,4,3), foot_contact (N,4) bool, foot_force_w (N,4,3) ground force on each foot,
      foot_force_n (N,4) its magnitude, forbidden_contact (N, len(robot.CONTACT_GROUP_NAMES)) bool,
      imu_gyro_b (N,3), imu_accel_b (N,3), imu_quat_wxyz (N,4) (the IMU site's orientation and angular velocity are
      those of the state after the step, as base_quat_wxyz; MuJoCo's sensordata after a step holds the state before
      it, which is what imu_accel_b still reads: acceleration needs the step's dynamics),
      unstable (N,) bool: MuJoCo raised a warning (e.g. diverging accelerations) in that env during the step;
      reset those envs (MuJoCo has already reset their data to the model defaults).
    """

    def __init__(self, model: mujoco.MjModel, n_envs: int, n_threads: int = 2, decimation: int = 5):
        if n_envs < 1:
            raise ValueError(f"n_envs must be >= 1, got {n_envs}")
        if n_threads < 1:
            raise ValueError(f"n_threads must be >= 1, got {n_threads} (the caller's thread counts as one)")
        if decimation < 1:
            raise ValueError(f"decimation must be >= 1, got {decimation}")
        self.model = model
        self.n_envs = n_envs
        self.decimation = decimation
        self.index = ModelIndex.of(model)
        self._imu_is_base = _imu_site_is_the_base_frame(model)
        self.control_dt_s = model.opt.timestep * decimation
        self._batch = mujoco.batch.Batch(model, n_envs, n_threads)
        self._qpos = self._batch.bind("qpos")
        self._qvel = self._batch.bind("qvel")
        self._ctrl = self._batch.bind("ctrl")
        self._time = self._batch.bind("time")
        self._sensordata = self._batch.bind("sensordata")
        self._pd = _slice_if_contiguous(self.index.pd_ctrl)
        self._ff = _slice_if_contiguous(self.index.ff_ctrl)
        if decimation == 1:
            # one substep: the bound sensordata (refreshed by every call) is the whole record, and Batch.step
            # skips rollout's per-call record set-up
            self._record = {"sensordata": self._sensordata[:, None, :]}
        else:
            self._record = {"sensordata": np.zeros((n_envs, decimation, model.nsensordata))}
        self._kd = np.broadcast_to(-model.actuator_biasprm[self.index.pd_ctrl, 2], (n_envs, robot.N_JOINTS)).copy()
        self._gainprm: np.ndarray | None = None
        self._biasprm: np.ndarray | None = None
        self._warnings = self._warning_counts()
        self.unstable = np.zeros(n_envs, dtype=bool)
        self._cache: dict[str, np.ndarray] = {}
        self._batch.reset(keyframe=-1, stage=_STAGE_NONE)
        self.set_state(np.arange(n_envs), np.tile(home_qpos(model), (n_envs, 1)))

    # ----------------------------------------------------------------------------------------------- control
    def step(self, q_target: np.ndarray, tau_ff: np.ndarray | float = 0.0, dq_target: np.ndarray | float = 0.0,
             delay_substeps: np.ndarray | None = None) -> None:
        """Hold targets for `decimation` substeps: tau = clip(kp (q* - q) + kd (dq* - dq) + tau_ff, +-limit).

        delay_substeps (N,) ints in [0, decimation): action latency. Env i keeps the previous step's targets for its
        first delay_substeps[i] substeps and switches to the new ones after, as a robot whose command arrives
        delay * timestep late. None (or all zero) applies the new targets from the first substep.
        """
        n = self.n_envs
        delay = self._check_delay(delay_substeps)
        previous = self._ctrl.copy() if delay is not None else None
        self._ctrl[:, self._pd] = _as_batch(q_target, n, "q_target")
        # the motor actuator carries tau_ff and the kd dq* half of the damping term (the PD bias has -kd dq)
        if np.isscalar(dq_target) and dq_target == 0.0:
            if np.isscalar(tau_ff):
                if not math.isfinite(tau_ff):
                    raise ValueError("tau_ff: contains NaN or Inf")
                self._ctrl[:, self._ff] = tau_ff
            else:
                self._ctrl[:, self._ff] = _as_batch(tau_ff, n, "tau_ff")
        else:
            self._ctrl[:, self._ff] = _as_batch(tau_ff, n, "tau_ff") + self._kd * _as_batch(dq_target, n, "dq_target")
        if delay is not None:
            # per substep controls: the previous targets while substep < delay, the new ones after
            late = np.arange(self.decimation)[None, :] < delay[:, None]
            control = np.where(late[:, :, None], previous[:, None, :], self._ctrl[:, None, :])
            self._batch.rollout(self.decimation, control=control, control_spec=_STATE_CTRL,
                                record=("sensordata",), out=self._record)
        elif self.decimation == 1:
            self._batch.step()
        else:
            self._batch.rollout(self.decimation, record=("sensordata",), out=self._record)
        self._refresh()

    def _check_delay(self, delay_substeps: np.ndarray | None) -> np.ndarray | None:
        """Validated (N,) int64 delays, or None when there is no delay to apply."""
        if delay_substeps is None:
            return None
        delay = np.asarray(delay_substeps)
        if delay.shape != (self.n_envs,) or not np.issubdtype(delay.dtype, np.integer):
            raise ValueError(f"delay_substeps: expected ({self.n_envs},) integers, got {delay.dtype} {delay.shape}")
        if delay.min() < 0 or delay.max() >= self.decimation:
            raise ValueError(f"delay_substeps: values must be in [0, {self.decimation}) (the decimation), got "
                             f"[{delay.min()}, {delay.max()}]")
        return delay.astype(np.int64) if delay.any() else None

    def set_gains(self, kp: np.ndarray | float, kd: np.ndarray | float, env_ids: np.ndarray | None = None) -> None:
        """Per-env PD gains (scalars, (12,) or (k,12)); they stay until changed. Negative gains are rejected."""
        ids = np.arange(self.n_envs) if env_ids is None else np.asarray(env_ids, dtype=np.int64)
        kp_b = _as_batch(kp, len(ids), "kp")
        kd_b = _as_batch(kd, len(ids), "kd")
        if np.any(kp_b < 0) or np.any(kd_b < 0):
            raise ValueError("kp and kd must be >= 0")
        if self._gainprm is None:
            self._gainprm = self._batch.expand("actuator_gainprm")
            self._biasprm = self._batch.expand("actuator_biasprm")
        pd = self.index.pd_ctrl
        self._gainprm[ids[:, None], pd[None, :], 0] = kp_b
        self._biasprm[ids[:, None], pd[None, :], 1] = -kp_b
        self._biasprm[ids[:, None], pd[None, :], 2] = -kd_b
        self._kd[ids] = kd_b

    def model_field(self, name: str) -> np.ndarray:
        """Live per-env (N, ...) values of an MjModel field (e.g. geom_friction, body_mass, dof_armature) for
        domain randomisation; after writing a field that mj_setConst reads (masses, inertias), call
        apply_model_fields()."""
        return self._batch.expand(name)

    def apply_model_fields(self, env_ids: np.ndarray | None = None) -> None:
        self._batch.set_const(None if env_ids is None else np.asarray(env_ids, dtype=np.int64))

    # ------------------------------------------------------------------------------------------------- state
    def set_state(self, env_ids: np.ndarray, qpos: np.ndarray, qvel: np.ndarray | None = None) -> None:
        """Reset envs `env_ids` to (qpos, qvel): time, controls and solver warm start are cleared too.

        Readouts of the reset envs are recomputed (mj_forward); those of the other envs are unchanged.
        """
        ids = np.atleast_1d(np.asarray(env_ids, dtype=np.int64))
        if ids.size == 0:
            return
        if ids.min() < 0 or ids.max() >= self.n_envs:
            raise ValueError(f"env_ids out of range [0, {self.n_envs})")
        qpos = _as_batch(qpos, len(ids), "qpos", self.model.nq).copy()
        qvel = np.zeros((len(ids), self.model.nv)) if qvel is None else _as_batch(qvel, len(ids), "qvel", self.model.nv)
        quat = slice(self.index.root_qpos + 3, self.index.root_qpos + 7)
        qpos[:, quat] = rotations.normalize(qpos[:, quat])
        self._batch.reset(ids, stage=_STAGE_NONE)
        self._qpos[ids] = qpos
        self._qvel[ids] = qvel
        # until the next step, the PD holds the reset pose rather than pulling to zero
        self._ctrl[ids[:, None], self.index.pd_ctrl[None, :]] = qpos[:, self.index.joint_qpos]
        self._batch.forward(ids, stage=_STAGE_ACC)
        if self.decimation > 1:
            self._record["sensordata"][ids] = self._sensordata[ids][:, None, :]
        self._warnings[ids] = self._warning_counts()[ids]
        self._cache = {}
        self.unstable[ids] = False

    @property
    def qpos(self) -> np.ndarray:
        return self._qpos.copy()

    @property
    def qvel(self) -> np.ndarray:
        return self._qvel.copy()

    @property
    def time_s(self) -> np.ndarray:
        return self._time.copy()

    def sensor(self, name: str) -> np.ndarray:
        """(N, dim) reading of a named sensor at the last substep."""
        sensor = self.model.sensor(name)
        start = int(sensor.adr[0])
        return self._record["sensordata"][:, -1, start:start + int(sensor.dim[0])].copy()

    def get_data(self, env: int) -> mujoco.MjData:
        """One env as an MjData (state + mj_forward), e.g. for rendering or mj_ray."""
        data = self._batch.get_data(env)
        mujoco.mj_forward(self.model, data)
        return data

    # --------------------------------------------------------------------------------------------- readouts
    def _warning_counts(self) -> np.ndarray:
        return self._batch.warning[..., 1].sum(axis=1)

    def _refresh(self) -> None:
        """After a call: drop the cached readouts (computed on first access) and check stability."""
        self._cache = {}
        warnings = self._warning_counts()
        self.unstable = (warnings > self._warnings) | ~np.isfinite(self._qpos).all(axis=1) | \
            ~np.isfinite(self._qvel).all(axis=1)
        self._warnings = warnings

    def _cached(self, name: str, compute) -> np.ndarray:
        value = self._cache.get(name)
        if value is None:
            value = self._cache[name] = compute()
        return value

    @property
    def _last(self) -> np.ndarray:
        return self._record["sensordata"][:, -1]

    @property
    def base_pos_w(self) -> np.ndarray:
        start = self.index.root_qpos
        return self._cached("base_pos_w", lambda: self._qpos[:, start:start + 3].copy())

    @property
    def base_quat_wxyz(self) -> np.ndarray:
        start = self.index.root_qpos + 3
        return self._cached("base_quat_wxyz", lambda: self._qpos[:, start:start + 4].copy())

    @property
    def base_lin_vel_w(self) -> np.ndarray:
        start = self.index.root_dof
        return self._cached("base_lin_vel_w", lambda: self._qvel[:, start:start + 3].copy())

    @property
    def base_ang_vel_b(self) -> np.ndarray:
        # MuJoCo's free-joint angular velocity is already in the body frame
        start = self.index.root_dof + 3
        return self._cached("base_ang_vel_b", lambda: self._qvel[:, start:start + 3].copy())

    @property
    def base_lin_vel_b(self) -> np.ndarray:
        return self._cached("base_lin_vel_b",
                            lambda: rotations.quat_rotate_inverse(self.base_quat_wxyz, self.base_lin_vel_w))

    @property
    def joint_pos(self) -> np.ndarray:
        return self._cached("joint_pos", lambda: self._qpos[:, self.index.joint_qpos])

    @property
    def joint_vel(self) -> np.ndarray:
        return self._cached("joint_vel", lambda: self._qvel[:, self.index.joint_dof])

    @property
    def joint_torque(self) -> np.ndarray:
        return self._cached("joint_torque", lambda: self._last[:, self.index.torque])

    @property
    def foot_pos_w(self) -> np.ndarray:
        return self._cached("foot_pos_w", lambda: self._last[:, self.index.foot_pos])

    @property
    def foot_force_w(self) -> np.ndarray:
        # the contact sensor's normal points from the foot (geom1) to the ground: negate for the force on the foot
        return self._cached("foot_force_w", lambda: -self._last[:, self.index.foot_force])

    @property
    def foot_force_n(self) -> np.ndarray:
        return self._cached("foot_force_n", lambda: np.linalg.norm(self.foot_force_w, axis=-1))

    @property
    def foot_contact(self) -> np.ndarray:
        return self._cached("foot_contact",
                            lambda: (self._record["sensordata"][:, :, self.index.foot_found] > 0).any(axis=1))

    @property
    def forbidden_contact(self) -> np.ndarray:
        return self._cached("forbidden_contact",
                            lambda: (self._record["sensordata"][:, :, self.index.group_found] > 0).any(axis=1))

    @property
    def imu_gyro_b(self) -> np.ndarray:
        if self._imu_is_base:  # the site turns with the base: the free joint's body-frame rate, after the step
            return self.base_ang_vel_b
        return self._cached("imu_gyro_b", lambda: self._last[:, self.index.gyro])

    @property
    def imu_quat_wxyz(self) -> np.ndarray:
        if self._imu_is_base:
            return self.base_quat_wxyz
        return self._cached("imu_quat_wxyz", lambda: self._last[:, self.index.imu_quat])

    @property
    def imu_accel_b(self) -> np.ndarray:
        return self._cached("imu_accel_b", lambda: self._last[:, self.index.accel])
