"""ament_python packaging of jumper_policy: the controller core, its ROS 2 node (controller), recorder, replay and
loop_timing tools."""

import os
import pathlib

from setuptools import find_packages, setup

PACKAGE = "jumper_policy"
# colcon runs this file through a symlink in its build directory: resolve it to find the repository's data.
HERE = pathlib.Path(__file__).resolve().parent
REPO = HERE.parent


def repo_data(dest: str, root: str, patterns: tuple[str, ...]) -> list[tuple[str, list[str]]]:
    """data_files entries installing the repository files under `root` that match `patterns` into `dest`,
    keeping their subdirectories.

    Globbed when setup.py runs, so files that do not exist yet are simply not installed. colcon requires source
    paths relative to the package, hence the ../ paths for the repo-level config/ and models/ directories.
    """
    base = REPO / root
    groups: dict[str, list[str]] = {}
    for pattern in patterns:
        for path in base.glob(pattern):
            if path.is_file():
                target = pathlib.PurePosixPath(dest, path.parent.relative_to(base).as_posix())
                groups.setdefault(str(target), []).append(os.path.relpath(path, HERE))
    return [(target, sorted(set(sources))) for target, sources in sorted(groups.items())]


setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        *repo_data(f"share/{PACKAGE}/config", "config", ("controller*.yaml",)),
        # Exported policies: the ONNX graph (contract inside) and its machine-readable card, per stage directory.
        *repo_data(f"share/{PACKAGE}/models/policies", "models/policies", ("**/*.onnx", "**/card.json")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="JumpER maintainers",
    maintainer_email="jumper@example.com",
    description="JumpER controller core, its ROS 2 node and MCAP recorder, replay and loop-timing tools",
    license="BSD-3-Clause",
    entry_points={
        "console_scripts": [
            "controller = jumper_policy.node:main",
            "replay = jumper_policy.replay:main",
            "recorder = jumper_policy.recorder:main",
            "loop_timing = jumper_policy.loop_timing:main",
        ],
    },
)
