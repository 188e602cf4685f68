"""A small process launcher for this stack, standing in for `ros2 launch` (not installable here).

Executables are resolved exactly as `ros2 run <pkg> <exe>` resolves them: the package's prefix from the ament index
plus `lib/<pkg>/<exe>`. Every child gets its own process group and is tied to this process with PR_SET_PDEATHSIG,
so an interrupted demo or test leaves no orphans.
"""

from __future__ import annotations

import ctypes
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

_PR_SET_PDEATHSIG = 1


class LaunchError(RuntimeError):
    """An executable that cannot be found or a process that died while it was expected to run."""


def resolve_executable(package: str, executable: str) -> Path:
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix

    try:
        prefix = Path(get_package_prefix(package))
    except PackageNotFoundError as exc:
        raise LaunchError(
            f"package {package!r} not found in AMENT_PREFIX_PATH; source ros2_ws/install/setup.bash first"
        ) from exc
    path = prefix / "lib" / package / executable
    if not (path.is_file() and os.access(path, os.X_OK)):
        raise LaunchError(f"{package} has no executable {executable!r} at {path}")
    return path


def _die_with_parent() -> None:
    os.setpgrp()
    libc = ctypes.CDLL("libc.so.6", use_errno=True)
    libc.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)


@dataclass
class Process:
    name: str
    popen: subprocess.Popen
    log_path: Path | None

    def alive(self) -> bool:
        return self.popen.poll() is None

    def tail(self, n: int = 30) -> str:
        if self.log_path is None or not self.log_path.exists():
            return ""
        return "\n".join(self.log_path.read_text(errors="replace").splitlines()[-n:])


@dataclass
class Launcher:
    """Starts ROS executables with a shared environment (domain id, discovery range) and stops them all."""

    domain_id: int
    log_dir: Path
    extra_env: dict[str, str] = field(default_factory=dict)
    processes: list[Process] = field(default_factory=list)

    def env(self) -> dict[str, str]:
        env = dict(os.environ)
        env["ROS_DOMAIN_ID"] = str(self.domain_id)
        env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        env["PYTHONUNBUFFERED"] = "1"
        env.update(self.extra_env)
        return env

    def start(
        self, package: str, executable: str, params_file: Path | None = None, params: dict | None = None,
        name: str | None = None, args: list[str] | None = None,
    ) -> Process:
        cmd = [str(resolve_executable(package, executable))] + list(args or [])
        ros_args = []
        if params_file is not None:
            ros_args += ["--params-file", str(params_file)]
        for key, value in (params or {}).items():
            ros_args += ["-p", f"{key}:={_param_text(value)}"]
        if ros_args:
            cmd += ["--ros-args"] + ros_args
        name = name or executable
        self.log_dir.mkdir(parents=True, exist_ok=True)
        log_path = self.log_dir / f"{name}.log"
        log = open(log_path, "w")
        popen = subprocess.Popen(
            cmd, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, env=self.env(),
            preexec_fn=_die_with_parent,
        )
        proc = Process(name, popen, log_path)
        self.processes.append(proc)
        return proc

    def check_alive(self) -> None:
        for proc in self.processes:
            if not proc.alive():
                raise LaunchError(f"{proc.name} exited with code {proc.popen.returncode}:\n{proc.tail()}")

    def stop(self, proc: Process, timeout_s: float = 5.0) -> int | None:
        if proc.alive():
            try:
                os.killpg(proc.popen.pid, signal.SIGINT)
            except ProcessLookupError:
                pass
            try:
                proc.popen.wait(timeout_s)
            except subprocess.TimeoutExpired:
                try:
                    os.killpg(proc.popen.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
                try:
                    proc.popen.wait(timeout_s)
                except subprocess.TimeoutExpired:
                    pass  # unkillable (e.g. stuck in the kernel): reported by returncode None, never a hang here
        return proc.popen.returncode

    def stop_all(self, timeout_s: float = 5.0) -> None:
        for proc in reversed(self.processes):
            self.stop(proc, timeout_s)

    def __enter__(self) -> "Launcher":
        return self

    def __exit__(self, *exc) -> None:
        self.stop_all()


def _param_text(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_param_text(v) for v in value) + "]"
    return str(value)


def wait_for(predicate, timeout_s: float, period_s: float = 0.05, what: str = "condition") -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return
        time.sleep(period_s)
    raise TimeoutError(f"timed out after {timeout_s:.1f} s waiting for {what}")


if __name__ == "__main__":
    print(resolve_executable(sys.argv[1], sys.argv[2]))
