"""ament_python packaging of jumper_sim: the MuJoCo simulator core and its ROS 2 node (sim_node)."""

import os
import pathlib

from setuptools import find_packages, setup

PACKAGE = "jumper_sim"
# colcon runs this file through a symlink in its build directory: resolve it to find the repository's data.
HERE = pathlib.Path(__file__).resolve().parent
REPO = HERE.parent


def repo_data(dest: str, root: str, patterns: tuple[str, ...], exclude: tuple[str, ...] = ()
              ) -> list[tuple[str, list[str]]]:
    """data_files entries installing the repository files under `root` that match `patterns` (and none of
    `exclude`) into `dest`, keeping their subdirectories.

    Globbed when setup.py runs, so files that do not exist yet are simply not installed. colcon requires source
    paths relative to the package, hence the ../ paths for the repo-level config/ and models/ directories.
    """
    base = REPO / root
    groups: dict[str, list[str]] = {}
    for pattern in patterns:
        for path in base.glob(pattern):
            if path.is_file() and not any(path.match(skip) for skip in exclude):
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
        # The world's configs (sim*.yaml, terrain.yaml, ...): every top-level YAML but the controller's, which
        # jumper_policy installs. config/train/ stays with the trainer.
        *repo_data(f"share/{PACKAGE}/config", "config", ("*.yaml",), exclude=("controller*.yaml",)),
        # The Go2 model with the notice it is distributed under.
        *repo_data(f"share/{PACKAGE}/models/go2", "models/go2", ("*.xml", "LICENSE*", "NOTICE*")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="JumpER maintainers",
    maintainer_email="jumper@example.com",
    description="MuJoCo simulator of a Unitree Go2 on JumpER terrains, and its ROS 2 node",
    license="BSD-3-Clause",
    entry_points={
        "console_scripts": [
            "sim_node = jumper_sim.node:main",
        ],
    },
)
