"""The built workspace is what `ros2 run` and a new shell expect.

ros2run resolves `ros2 run <pkg> <exe>` as ament_index_python's get_package_prefix(pkg) + lib/<pkg>/<exe>; there
is no ros2 CLI here, so resolve the same way and check the result. A clean shell that sources only
ros2_ws/install/setup.bash must get rclpy and jumper_msgs (the venv underlay is chained in).
"""

from __future__ import annotations

import importlib.metadata
import os
import pathlib
import subprocess

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]
SETUP_BASH = REPO / "ros2_ws" / "install" / "setup.bash"

# The fixed seams (docs/DESIGN.md and the packages' setup.py): package, executable, entry point.
EXECUTABLES = [
    ("jumper_sim", "sim_node", "jumper_sim.node:main"),
    ("jumper_policy", "controller", "jumper_policy.node:main"),
    ("jumper_policy", "replay", "jumper_policy.replay:main"),
    ("jumper_policy", "recorder", "jumper_policy.recorder:main"),
    ("jumper_policy", "loop_timing", "jumper_policy.loop_timing:main"),
]


@pytest.mark.parametrize(("package", "executable", "entry_point"), EXECUTABLES)
def test_executable_resolves_like_ros2_run(package, executable, entry_point):
    from ament_index_python.packages import get_package_prefix

    path = pathlib.Path(get_package_prefix(package)) / "lib" / package / executable
    assert path.is_file(), f"ros2 run {package} {executable}: {path} does not exist"
    assert os.access(path, os.X_OK), f"{path} is not executable"
    shebang = path.read_text().splitlines()[0]
    assert shebang.startswith("#!"), f"{path} has no shebang"
    interpreter = pathlib.Path(shebang[2:].split()[0])
    assert interpreter.is_file(), f"{path} runs with {interpreter}, which does not exist"
    scripts = {ep.name: ep.value for ep in importlib.metadata.distribution(package).entry_points
               if ep.group == "console_scripts"}
    assert scripts.get(executable) == entry_point, f"{package} console scripts: {scripts}"


def test_interfaces_are_indexed():
    from ament_index_python.packages import get_package_share_directory, get_packages_with_prefixes

    packages = get_packages_with_prefixes()
    for package in ("jumper_msgs", "jumper_sim", "jumper_policy", "rclpy", "sensor_msgs"):
        assert package in packages, f"{package} is not in the ament index (AMENT_PREFIX_PATH)"
    share = pathlib.Path(get_package_share_directory("jumper_msgs"))
    for name in ("msg/HeightMap.msg", "msg/JointCommand.msg", "msg/ControllerStatus.msg", "msg/EpisodeStatus.msg",
                 "srv/ResetSim.srv", "srv/SetMode.srv"):
        assert (share / name).is_file(), f"{share / name} was not installed"


def _installed_data():
    """(repo file, installed path) for every data file the two setup.py files glob from the repository."""
    pairs = []
    for path in sorted((REPO / "config").glob("*.yaml")):
        owner = "jumper_policy" if path.name.startswith("controller") else "jumper_sim"
        pairs.append((path, (owner, "config", path.name)))
    for path in sorted((REPO / "models" / "go2").glob("*.xml")):
        pairs.append((path, ("jumper_sim", "models", "go2", path.name)))
    policies = REPO / "models" / "policies"
    for pattern in ("**/*.onnx", "**/card.json"):
        for path in sorted(policies.glob(pattern)):
            pairs.append((path, ("jumper_policy", "models", "policies", *path.relative_to(policies).parts)))
    for package in ("jumper_sim", "jumper_policy"):
        pairs.append((REPO / package / "package.xml", (package, "package.xml")))
    return pairs


_DATA = _installed_data()


@pytest.mark.parametrize(("source", "installed"), _DATA, ids=["/".join(installed) for _, installed in _DATA])
def test_repo_data_is_installed_into_share(source, installed):
    from ament_index_python.packages import get_package_share_directory

    package, *rest = installed
    target = pathlib.Path(get_package_share_directory(package), *rest)
    assert target.exists(), f"{source.relative_to(REPO)} is not installed as {target}"
    # --symlink-install: the installed file is the repository file, so edits need no rebuild.
    assert target.samefile(source), f"{target} is not the repository's {source.relative_to(REPO)}"


def test_clean_shell_needs_only_setup_bash():
    """`env -i bash`, source ros2_ws/install/setup.bash, and ROS 2 plus our packages import."""
    script = (
        f"source '{SETUP_BASH}' && "
        "python3 -c 'import rclpy, jumper_msgs.msg, jumper_sim, jumper_policy, sys; "
        "from jumper_msgs.msg import HeightMap; rclpy.init(); n = rclpy.create_node(\"clean_shell_probe\"); "
        "n.destroy_node(); rclpy.shutdown(); print(sys.prefix)'"
    )
    clean_env = [f"HOME={os.environ.get('HOME', '/tmp')}", f"ROS_DOMAIN_ID={os.environ['ROS_DOMAIN_ID']}",
                 "ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST"]
    result = subprocess.run(["env", "-i", *clean_env, "bash", "--noprofile", "--norc", "-c", script],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, f"clean shell failed: {result.stderr.strip()[-2000:]}"
    assert "not found" not in result.stderr, f"setup.bash warned: {result.stderr.strip()}"
    assert pathlib.Path(result.stdout.strip()) == REPO / ".venv", \
        f"python3 in the sourced shell is {result.stdout.strip()}, not the project venv"
