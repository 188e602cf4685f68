"""Model assembly (MjSpec): the Go2 of models/go2/go2.xml + a flat floor or a terrain heightfield + PhysicsConfig.

Also `ModelIndex`: every MuJoCo index the cores need, resolved once by name (robot.py holds the names).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import mujoco
import numpy as np

from jumper_sim import robot
from jumper_sim.config import PhysicsConfig

_INTEGRATORS = {
    "Euler": mujoco.mjtIntegrator.mjINT_EULER,
    "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
    "RK4": mujoco.mjtIntegrator.mjINT_RK4,
}
_CONES = {"pyramidal": mujoco.mjtCone.mjCONE_PYRAMIDAL, "elliptic": mujoco.mjtCone.mjCONE_ELLIPTIC}
_SOLVERS = {"Newton": mujoco.mjtSolver.mjSOL_NEWTON, "CG": mujoco.mjtSolver.mjSOL_CG, "PGS": mujoco.mjtSolver.mjSOL_PGS}

TERRAIN_GEOM_NAME = "terrain"


def _height_field_of(terrain: Any) -> Any:
    """Accept a HeightField or anything carrying one (a Terrain with `.height_field` / `.heightfield`)."""
    for attr in ("height_field", "heightfield", "hfield"):
        if hasattr(terrain, attr):
            return getattr(terrain, attr)
    return terrain


def _add_visual_defaults(spec: mujoco.MjSpec) -> None:
    # Only rendering uses these (offscreen video): a checker floor and a light; they cost nothing in mj_step.
    spec.add_texture(name="grid", type=mujoco.mjtTexture.mjTEXTURE_2D, builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
                     rgb1=[0.2, 0.3, 0.4], rgb2=[0.1, 0.2, 0.3], width=256, height=256)
    material = spec.add_material(name="ground", texrepeat=[1, 1], texuniform=True, reflectance=0.1)
    material.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "grid"
    spec.worldbody.add_light(name="sun", pos=[0, 0, 3], dir=[0, 0, -1], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL)


def _add_flat_floor(spec: mujoco.MjSpec, friction: float) -> None:
    spec.worldbody.add_geom(name=TERRAIN_GEOM_NAME, type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05],
                            material="ground", contype=1, conaffinity=1, condim=3, friction=[friction, 0.005, 0.0001])


def _set_ground(geom: Any, friction: float) -> None:
    geom.material = "ground"
    geom.contype = 1
    geom.conaffinity = 1
    geom.condim = 3
    geom.friction = [friction, 0.005, 0.0001]


def _add_hfield(spec: mujoco.MjSpec, height_field: Any, friction: float) -> None:
    # terrain.py owns the HeightField -> hfield mapping (one implementation, the one its sample() is tested against)
    from jumper_sim.terrain import add_hfield_to_spec

    _set_ground(add_hfield_to_spec(spec, height_field, name=TERRAIN_GEOM_NAME), friction)


def _add_terrain_boxes(spec: mujoco.MjSpec, height_field: Any, friction: float) -> None:
    # world geoms like the hfield: the contact sensors (geom1/body1 only) see them all, ModelIndex.terrain_geoms
    # finds them as the world's geoms
    from jumper_sim.terrain_geoms import add_terrain_geoms

    for geom in add_terrain_geoms(spec, height_field, name=TERRAIN_GEOM_NAME):
        _set_ground(geom, friction)


def build_spec(physics: PhysicsConfig, terrain: Any = None, collision: str | None = None) -> mujoco.MjSpec:
    """The MjSpec behind build_model, for callers that add more (e.g. extra geoms of a terrain)."""
    spec = mujoco.MjSpec.from_file(str(robot.model_path()))
    spec.option.timestep = physics.timestep_s
    spec.option.integrator = _INTEGRATORS[physics.integrator]
    spec.option.cone = _CONES[physics.cone]
    spec.option.solver = _SOLVERS[physics.solver]
    spec.option.iterations = physics.iterations
    spec.option.ls_iterations = physics.ls_iterations
    spec.option.impratio = physics.impratio
    for name in robot.PD_ACTUATOR_NAMES:
        actuator = spec.actuator(name)
        actuator.gainprm[0] = physics.kp
        actuator.biasprm[1] = -physics.kp
        actuator.biasprm[2] = -physics.kd
    for name in robot.FOOT_GEOM_NAMES:
        foot = spec.geom(name)
        foot.condim = physics.foot_condim
        foot.friction[0] = physics.foot_friction
        foot.solimp[:3] = physics.foot_solimp
    _add_visual_defaults(spec)
    if terrain is None:
        _add_flat_floor(spec, physics.floor_friction)
        return spec
    height_field = _height_field_of(terrain)
    from jumper_sim.terrain_geoms import check_collision_mode

    mode = check_collision_mode(getattr(height_field, "collision", "hfield") if collision is None else collision)
    if mode == "boxes":
        _add_terrain_boxes(spec, height_field, physics.floor_friction)
    else:
        _add_hfield(spec, height_field, physics.floor_friction)
    return spec


def build_model(physics: PhysicsConfig, terrain: Any = None, collision: str | None = None) -> mujoco.MjModel:
    """Compile the Go2 on a flat plane (terrain None) or on the terrain's HeightField: as one hfield geom, or as boxes
    plus hfields for rough parts (jumper_sim/terrain_geoms.py). collision "hfield" | "boxes"; None takes the
    HeightField's own `collision` (TerrainConfig.collision, default "hfield")."""
    return build_spec(physics, terrain, collision).compile()


def _sensor_slice(model: mujoco.MjModel, name: str) -> slice:
    sensor = model.sensor(name)
    start = int(sensor.adr[0])
    return slice(start, start + int(sensor.dim[0]))


@dataclasses.dataclass(frozen=True)
class ModelIndex:
    """Indices into qpos/qvel/ctrl/sensordata, resolved by name once per model."""

    joint_qpos: np.ndarray  # (12,) qpos addresses in contract order
    joint_dof: np.ndarray  # (12,) qvel addresses
    pd_ctrl: np.ndarray  # (12,) ctrl indices of the PD actuators
    ff_ctrl: np.ndarray  # (12,) ctrl indices of the feed-forward motors
    root_qpos: int  # base position at [root_qpos:root_qpos+3], quaternion (w, x, y, z) after it
    root_dof: int  # world linear velocity at [root_dof:+3], body angular velocity at [+3:+6]
    base_body: int
    foot_geoms: np.ndarray  # (4,)
    gyro: slice
    accel: slice
    imu_quat: slice
    torque: np.ndarray  # (12,) sensordata indices of the applied joint torques
    foot_found: np.ndarray  # (4,) sensordata index of each foot's `found` count
    foot_force: np.ndarray  # (4, 3) sensordata indices of each foot's net contact force (world frame)
    foot_pos: np.ndarray  # (4, 3) sensordata indices of the foot sphere centres (world frame)
    group_found: np.ndarray  # (n_groups,) sensordata index of each forbidden-contact group's `found` count
    terrain_geom: int  # the geom named "terrain" (the plane, the hfield, or the first geom of the box terrain)
    terrain_geoms: np.ndarray  # every terrain geom (the world's geoms: one, or the boxes): set friction on all of them

    @classmethod
    def of(cls, model: mujoco.MjModel) -> "ModelIndex":
        def ids(kind: mujoco.mjtObj, names: tuple[str, ...]) -> np.ndarray:
            out = np.array([mujoco.mj_name2id(model, kind, n) for n in names], dtype=np.int64)
            missing = [n for n, i in zip(names, out) if i < 0]
            if missing:
                raise ValueError(f"model lacks {kind.name} {', '.join(missing)}")
            return out

        joints = ids(mujoco.mjtObj.mjOBJ_JOINT, robot.JOINT_NAMES)
        root = int(ids(mujoco.mjtObj.mjOBJ_JOINT, (robot.ROOT_JOINT_NAME,))[0])

        def sensor_start(name: str) -> int:
            return _sensor_slice(model, name).start

        terrain_geom = int(ids(mujoco.mjtObj.mjOBJ_GEOM, (TERRAIN_GEOM_NAME,))[0])
        # the terrain is the world's geoms (the robot's are all in its bodies); terrain_geom first
        world = np.flatnonzero(model.geom_bodyid == 0).astype(np.int64)
        terrain_geoms = np.concatenate(([terrain_geom], world[world != terrain_geom])).astype(np.int64)

        return cls(
            joint_qpos=model.jnt_qposadr[joints].astype(np.int64),
            joint_dof=model.jnt_dofadr[joints].astype(np.int64),
            pd_ctrl=ids(mujoco.mjtObj.mjOBJ_ACTUATOR, robot.PD_ACTUATOR_NAMES),
            ff_ctrl=ids(mujoco.mjtObj.mjOBJ_ACTUATOR, robot.FF_ACTUATOR_NAMES),
            root_qpos=int(model.jnt_qposadr[root]),
            root_dof=int(model.jnt_dofadr[root]),
            base_body=int(ids(mujoco.mjtObj.mjOBJ_BODY, (robot.BASE_BODY_NAME,))[0]),
            foot_geoms=ids(mujoco.mjtObj.mjOBJ_GEOM, robot.FOOT_GEOM_NAMES),
            gyro=_sensor_slice(model, robot.GYRO_SENSOR),
            accel=_sensor_slice(model, robot.ACCEL_SENSOR),
            imu_quat=_sensor_slice(model, robot.QUAT_SENSOR),
            torque=np.array([sensor_start(n) for n in robot.TORQUE_SENSOR_NAMES]),
            foot_found=np.array([sensor_start(n) for n in robot.FOOT_CONTACT_SENSOR_NAMES]),
            foot_force=np.array([[sensor_start(n) + 1 + k for k in range(3)] for n in robot.FOOT_CONTACT_SENSOR_NAMES]),
            foot_pos=np.array([[sensor_start(n) + k for k in range(3)] for n in robot.FOOT_POS_SENSOR_NAMES]),
            group_found=np.array([sensor_start(n) for n in robot.CONTACT_GROUP_SENSOR_NAMES]),
            terrain_geom=terrain_geom,
            terrain_geoms=terrain_geoms,
        )


def home_qpos(model: mujoco.MjModel, xy: tuple[float, float] = (0.0, 0.0), z: float | None = None,
              yaw_rad: float = 0.0) -> np.ndarray:
    """qpos of the home pose (robot.DEFAULT_JOINT_POS) with the base at (x, y, z) and the given yaw."""
    index = ModelIndex.of(model)
    qpos = model.qpos0.copy()
    base_z = robot.DEFAULT_BASE_HEIGHT_M if z is None else z
    qpos[index.root_qpos:index.root_qpos + 3] = (xy[0], xy[1], base_z)
    qpos[index.root_qpos + 3:index.root_qpos + 7] = (np.cos(yaw_rad / 2), 0.0, 0.0, np.sin(yaw_rad / 2))
    qpos[index.joint_qpos] = robot.DEFAULT_JOINT_POS
    return qpos
