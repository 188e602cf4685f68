"""The one place for the Go2's names, order, default pose and limits.

Joint order is the Unitree SDK motor order (FR, FL, RR, RL legs; hip, thigh, calf per leg). Everything else in the
stack resolves MuJoCo indices from these names, never from positions in an array.
"""

from __future__ import annotations

import pathlib

import numpy as np

LEG_NAMES: tuple[str, ...] = ("FR", "FL", "RR", "RL")
PART_NAMES: tuple[str, ...] = ("hip", "thigh", "calf")
JOINT_NAMES: tuple[str, ...] = tuple(f"{leg}_{part}_joint" for leg in LEG_NAMES for part in PART_NAMES)
N_JOINTS = len(JOINT_NAMES)

# Foot collision geoms are named after their leg (Menagerie convention); the matching sites mark the sphere centres.
FOOT_GEOM_NAMES: tuple[str, ...] = LEG_NAMES
FOOT_SITE_NAMES: tuple[str, ...] = tuple(f"{leg}_foot" for leg in LEG_NAMES)
BASE_BODY_NAME = "base"
ROOT_JOINT_NAME = "root"
IMU_SITE_NAME = "imu"

# Actuators in models/go2/go2.xml: a PD `general` actuator and a feed-forward `motor` per joint.
PD_ACTUATOR_NAMES: tuple[str, ...] = tuple(f"{leg}_{part}_pd" for leg in LEG_NAMES for part in PART_NAMES)
FF_ACTUATOR_NAMES: tuple[str, ...] = tuple(f"{leg}_{part}_ff" for leg in LEG_NAMES for part in PART_NAMES)

# Sensors in models/go2/go2.xml.
GYRO_SENSOR = "imu_gyro"
ACCEL_SENSOR = "imu_acc"
QUAT_SENSOR = "imu_quat"
TORQUE_SENSOR_NAMES: tuple[str, ...] = tuple(f"{leg}_{part}_torque" for leg in LEG_NAMES for part in PART_NAMES)
FOOT_CONTACT_SENSOR_NAMES: tuple[str, ...] = tuple(f"{leg}_foot_contact" for leg in LEG_NAMES)
FOOT_POS_SENSOR_NAMES: tuple[str, ...] = tuple(f"{leg}_foot_pos" for leg in LEG_NAMES)
# Forbidden-contact groups: the base (box + head) and each hip, thigh and calf (the calf group excludes the foot).
CONTACT_GROUP_NAMES: tuple[str, ...] = ("base",) + tuple(f"{leg}_{part}" for leg in LEG_NAMES for part in PART_NAMES)
CONTACT_GROUP_SENSOR_NAMES: tuple[str, ...] = tuple(f"{group}_touch" for group in CONTACT_GROUP_NAMES)

# Home pose (Menagerie keyframe "home").
_HOME_LEG = {"hip": 0.0, "thigh": 0.9, "calf": -1.8}
DEFAULT_JOINT_POS: np.ndarray = np.array([_HOME_LEG[part] for _ in LEG_NAMES for part in PART_NAMES])
DEFAULT_BASE_HEIGHT_M = 0.27

# Motor limits (Unitree Go2: 23.7 Nm hip/thigh, 45.43 Nm calf after the knee gearing).
_TORQUE_LIMIT = {"hip": 23.7, "thigh": 23.7, "calf": 45.43}
TORQUE_LIMITS_NM: np.ndarray = np.array([_TORQUE_LIMIT[part] for _ in LEG_NAMES for part in PART_NAMES])

# Joint ranges (Menagerie): front and rear thighs differ.
_RANGE = {
    ("F", "hip"): (-1.0472, 1.0472), ("R", "hip"): (-1.0472, 1.0472),
    ("F", "thigh"): (-1.5708, 3.4907), ("R", "thigh"): (-0.5236, 4.5379),
    ("F", "calf"): (-2.7227, -0.83776), ("R", "calf"): (-2.7227, -0.83776),
}
JOINT_LOWER_RAD: np.ndarray = np.array([_RANGE[(leg[0], part)][0] for leg in LEG_NAMES for part in PART_NAMES])
JOINT_UPPER_RAD: np.ndarray = np.array([_RANGE[(leg[0], part)][1] for leg in LEG_NAMES for part in PART_NAMES])

for _array in (DEFAULT_JOINT_POS, TORQUE_LIMITS_NM, JOINT_LOWER_RAD, JOINT_UPPER_RAD):
    _array.flags.writeable = False


def leg_index(leg: str) -> int:
    """Index of a leg in LEG_NAMES; a clear error for anything else."""
    if leg not in LEG_NAMES:
        raise ValueError(f"unknown leg {leg!r}; allowed: {', '.join(LEG_NAMES)}")
    return LEG_NAMES.index(leg)


def leg_contact_groups(leg: str) -> frozenset[str]:
    """The contact groups of one leg's links (hip, thigh, calf): what the paper's rule lets the stance leg touch."""
    return frozenset(f"{leg}_{part}" for part in PART_NAMES)


def model_path() -> pathlib.Path:
    """models/go2/go2.xml in the repository, else share/jumper_sim/models/go2/go2.xml of the installed package."""
    # resolve(): colcon --symlink-install links this file from the install space back into the repository.
    repo_file = pathlib.Path(__file__).resolve().parents[2] / "models" / "go2" / "go2.xml"
    if repo_file.is_file():
        return repo_file
    try:
        from ament_index_python.packages import get_package_share_directory

        share_file = pathlib.Path(get_package_share_directory("jumper_sim")) / "models" / "go2" / "go2.xml"
    except (ImportError, LookupError) as exc:
        raise FileNotFoundError(f"go2.xml not found at {repo_file} and jumper_sim is not installed ({exc})") from exc
    if not share_file.is_file():
        raise FileNotFoundError(f"go2.xml not found at {repo_file} nor at {share_file}")
    return share_file
