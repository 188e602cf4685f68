"""scripts/bootstrap.sh: idempotent, one clear line for a missing prerequisite, the ROS wheel fixes applied."""

from __future__ import annotations

import importlib.util
import os
import pathlib
import subprocess
import sys

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]
BOOTSTRAP = REPO / "scripts" / "bootstrap.sh"
VENV = REPO / ".venv"
# Lines the bootstrap prints only when it does work (installs or builds).
WORK_MARKERS = ("installing", "creating", "colcon build", "rewrote")


def _load_script(name: str):
    spec = importlib.util.spec_from_file_location(name, REPO / "scripts" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _bootstrap(env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(["/bin/bash", str(BOOTSTRAP)], capture_output=True, text=True, env=env, timeout=900)


def test_second_run_does_no_work():
    """Whatever the first run has to do (normally nothing: make test just ran it), the next one only checks."""
    first = _bootstrap()
    assert first.returncode == 0, f"bootstrap failed: {first.stderr.strip()[-2000:]}"
    second = _bootstrap()
    assert second.returncode == 0, f"bootstrap failed: {second.stderr.strip()[-2000:]}"
    output = (second.stdout + second.stderr).lower()
    redone = [marker for marker in WORK_MARKERS if marker in output]
    assert not redone, f"a second bootstrap did work again ({redone}):\n{second.stdout}{second.stderr}"


def _tool_dir(tmp_path: pathlib.Path, tools: list[str]) -> pathlib.Path:
    """A PATH directory holding only `tools` (linked from this machine's PATH)."""
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    search = os.environ.get("PATH", "")
    for tool in tools:
        for directory in search.split(os.pathsep):
            candidate = pathlib.Path(directory) / tool
            if candidate.is_file() and os.access(candidate, os.X_OK):
                (bin_dir / tool).symlink_to(candidate)
                break
        else:
            pytest.fail(f"{tool} is not on PATH, cannot build the test's tool directory")
    return bin_dir


def _base_python() -> str:
    """The interpreter the venv was made from: a real python3.11 outside the venv."""
    return os.path.realpath(getattr(sys, "_base_executable", sys.executable))


@pytest.mark.parametrize(("present", "missing"), [(["dirname"], "cmake"), (["dirname", "cmake"], "g++")])
def test_missing_tool_is_named_in_one_line(tmp_path, present, missing):
    env = {"PATH": str(_tool_dir(tmp_path, present)), "HOME": str(tmp_path), "JUMPER_PYTHON": _base_python()}
    result = _bootstrap(env)
    assert result.returncode != 0, "bootstrap succeeded without a prerequisite"
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, f"expected one line, got: {result.stderr}"
    assert f"missing prerequisite: {missing}" in lines[0], lines[0]
    assert "bootstrap:" not in result.stdout, "bootstrap did work before checking its prerequisites"


def test_missing_python_is_named_in_one_line(tmp_path):
    env = {"PATH": os.environ["PATH"], "HOME": str(tmp_path), "JUMPER_PYTHON": str(tmp_path / "python3.11")}
    result = _bootstrap(env)
    assert result.returncode != 0
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "missing prerequisite" in lines[0] and "python3.11" in lines[0], result.stderr


def test_missing_venv_module_is_named_in_one_line(tmp_path):
    """Debian ships ensurepip in python3.11-venv: without it `import ensurepip` fails, as simulated here by a
    shadowing module in front of the standard library."""
    shadow = tmp_path / "shadow"
    shadow.mkdir()
    (shadow / "ensurepip.py").write_text("raise ModuleNotFoundError(\"No module named 'ensurepip'\")\n")
    wrapper = tmp_path / "python3.11"
    wrapper.write_text(f"#!/bin/sh\nPYTHONPATH='{shadow}' exec '{_base_python()}' \"$@\"\n")
    wrapper.chmod(0o755)
    env = {"PATH": os.environ["PATH"], "HOME": str(tmp_path), "JUMPER_PYTHON": str(wrapper)}
    result = _bootstrap(env)
    assert result.returncode != 0
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "missing prerequisite" in lines[0] and "venv" in lines[0], result.stderr


def test_cmake_rewrite_replaces_both_build_machine_paths():
    fix = _load_script("fix_cmake_exports")
    text = ('INTERFACE_INCLUDE_DIRECTORIES "/opt/python/cp311-cp311/include/python3.11;'
            '/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include;${_IMPORT_PREFIX}/include"')
    fixed = fix.rewrite(text, "/py/include", "/np/include")
    assert fixed == 'INTERFACE_INCLUDE_DIRECTORIES "/py/include;/np/include;${_IMPORT_PREFIX}/include"'
    assert fix.rewrite(fixed, "/py/include", "/np/include") == fixed, "rewriting is not idempotent"


def test_venv_exports_name_no_build_machine_paths():
    exports = sorted((VENV / "share").glob("**/*Export.cmake"))
    assert exports, f"no exported CMake files under {VENV / 'share'}: is the venv set up?"
    stale = [str(path.relative_to(VENV)) for path in exports if "/opt/python/" in path.read_text()]
    assert not stale, f"fix 2 not applied to: {stale}"


def test_venv_matches_the_lock():
    result = subprocess.run([str(VENV / "bin" / "python"), str(REPO / "scripts" / "freeze_lock.py"), "--check"],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, f"the venv differs from requirements/lock.txt:\n{result.stdout}{result.stderr}"


def test_lock_pins_every_line():
    freeze = _load_script("freeze_lock")
    pins = freeze.read_lock(REPO / "requirements" / "lock.txt")
    for needed in ("ros-jazzy-rclpy", "ros-jazzy-rmw-fastrtps-cpp", "ros-jazzy-common-interfaces",
                   "colcon-common-extensions", "mujoco", "onnxruntime", "onnx", "pyyaml", "torch"):
        assert needed in pins, f"{needed} is not pinned in requirements/lock.txt"
    assert pins["torch"].startswith("2.13.0"), f"torch pinned to {pins['torch']}, not the CPU build 2.13.0"


def test_lock_holds_the_build_wheels_of_fix_1():
    """The metapackages do not pull in what building an interface package needs; the lock must name them."""
    freeze = _load_script("freeze_lock")
    pins = freeze.read_lock(REPO / "requirements" / "lock.txt")
    build_wheels = ["ament-cmake", "ament-package", "ament-cmake-include-directories", "ament-cmake-ros",
                    "ament-cmake-gmock", "ament-cmake-gtest", "ament-cmake-pytest", "rosidl-default-generators",
                    "rosidl-core-generators", "python-cmake-module"]
    missing = [f"ros-jazzy-{name}" for name in build_wheels if f"ros-jazzy-{name}" not in pins]
    assert not missing, f"requirements/lock.txt lacks the build wheels {missing}"


def test_pure_cores_import_in_a_plain_venv():
    # cwd="/" below: from the repository root, python -c would find the packages through the cwd instead.
    """Without sourcing ROS, jumper_dev.pth makes the packages importable, and importing them pulls no rclpy."""
    probe = ("import sys, jumper_sim, jumper_policy; "
             "print(jumper_sim.__path__[0]); print(jumper_policy.__path__[0]); print('rclpy' in sys.modules)")
    result = subprocess.run(["env", "-i", f"HOME={os.environ.get('HOME', '/tmp')}", str(VENV / "bin" / "python"),
                             "-c", probe], capture_output=True, text=True, timeout=120, cwd="/")
    assert result.returncode == 0, result.stderr
    sim_path, policy_path, rclpy_loaded = result.stdout.split()
    assert pathlib.Path(sim_path) == REPO / "jumper_sim" / "jumper_sim"
    assert pathlib.Path(policy_path) == REPO / "jumper_policy" / "jumper_policy"
    assert rclpy_loaded == "False", "importing jumper_sim / jumper_policy imported rclpy"


def test_jumper_train_is_an_editable_install_with_its_console_script():
    if not (REPO / "jumper_train" / "pyproject.toml").is_file():
        pytest.skip("jumper_train/pyproject.toml does not exist yet")
    script = VENV / "bin" / "jumper-train"
    assert script.is_file() and os.access(script, os.X_OK), f"{script} was not installed"
    probe = ("import importlib.metadata as m, jumper_train; d = m.distribution('jumper_train'); "
             "print([e.value for e in d.entry_points if e.name == 'jumper-train'][0]); print(list(jumper_train.__path__)[0])")
    result = subprocess.run(["env", "-i", f"HOME={os.environ.get('HOME', '/tmp')}", str(VENV / "bin" / "python"),
                             "-c", probe], capture_output=True, text=True, timeout=120, cwd="/")
    assert result.returncode == 0, result.stderr
    entry_point, module_dir = result.stdout.split()
    assert entry_point == "jumper_train.cli:main"
    # Editable: the package is the repository's directory, not a copy in site-packages.
    assert pathlib.Path(module_dir) == REPO / "jumper_train" / "jumper_train", module_dir
