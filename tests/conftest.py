"""Suite-wide test set-up: localhost-only DDS, a ROS domain of its own for every run and test, few threads.

`make test` runs pytest inside the ROS environment (scripts/with_ros.sh sources ros2_ws/install/setup.bash).
Tests that start ROS processes take the `ros_domain_id` fixture: it reserves a domain id no other test run on
this machine holds (a lock file per id), and exports it as ROS_DOMAIN_ID so subprocesses inherit it. Two test runs
at once (two agents, CI and a developer) therefore never see each other's topics.
"""

from __future__ import annotations

import fcntl
import os
import pathlib
import tempfile

import pytest

REPO_ROOT = pathlib.Path(__file__).resolve().parent.parent

# Set before any test module imports rclpy or torch, and inherited by every subprocess a test starts.
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
# The suite shares 2 cores with training runs: one math thread per process is plenty for small tests.
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

# FastDDS derives UDP ports from the domain id; 1..100 stays clear of 0 (what an unconfigured shell uses) and of
# the upper ids, whose ports collide with the ephemeral range on Linux.
_DOMAIN_IDS = range(1, 101)
_LOCK_DIR = pathlib.Path(tempfile.gettempdir()) / "jumper_ros_domains"


class _DomainLease:
    """An exclusive hold on one ROS domain id on this machine, released on close (or when the process dies)."""

    def __init__(self, start: int) -> None:
        _LOCK_DIR.mkdir(parents=True, exist_ok=True)
        ids = list(_DOMAIN_IDS)
        first = ids.index(start) if start in ids else 0
        for domain_id in ids[first:] + ids[:first]:
            handle = open(_LOCK_DIR / f"{domain_id}.lock", "w")
            try:
                fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                handle.close()
                continue
            self.domain_id = domain_id
            self._handle = handle
            return
        raise RuntimeError(f"all ROS domain ids {ids[0]}..{ids[-1]} are held by other test runs on this machine")

    def close(self) -> None:
        self._handle.close()


@pytest.fixture(scope="session")
def repo_root() -> pathlib.Path:
    return REPO_ROOT


@pytest.fixture(scope="session", autouse=True)
def _session_ros_domain():
    """A domain for the whole run, so even tests that do not ask for one stay off other runs' topics."""
    lease = _DomainLease(start=1 + os.getpid() % len(_DOMAIN_IDS))
    previous = os.environ.get("ROS_DOMAIN_ID")
    os.environ["ROS_DOMAIN_ID"] = str(lease.domain_id)
    yield lease.domain_id
    if previous is None:
        os.environ.pop("ROS_DOMAIN_ID", None)
    else:
        os.environ["ROS_DOMAIN_ID"] = previous
    lease.close()


@pytest.fixture
def ros_domain_id(_session_ros_domain, monkeypatch) -> int:
    """A fresh ROS domain id for one test, exported as ROS_DOMAIN_ID (subprocesses inherit it)."""
    lease = _DomainLease(start=1 + (_session_ros_domain + os.getpid()) % len(_DOMAIN_IDS))
    monkeypatch.setenv("ROS_DOMAIN_ID", str(lease.domain_id))
    yield lease.domain_id
    lease.close()
