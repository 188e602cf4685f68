"""Write or check requirements/lock.txt from the distributions installed in the project's venv.

Run with the venv's python: `.venv/bin/python scripts/freeze_lock.py` rewrites the lock,
`.venv/bin/python scripts/freeze_lock.py --check` lists what differs and exits 1 if anything does.

Why not `pip freeze`: the ros-jazzy-* wheels also ship `.egg-info` directories for each ROS package inside them
(action_msgs, builtin_interfaces, ...). pip freeze lists those as if they were distributions, but no index serves
them, so a lock built from freeze cannot be installed. Only `.dist-info` entries are real installed wheels.
Editable installs (our own jumper_train) and pip itself are left out: the bootstrap installs them separately.
"""

from __future__ import annotations

import argparse
import importlib.metadata
import json
import pathlib
import re
import sys

REPO = pathlib.Path(__file__).resolve().parent.parent
LOCK = REPO / "requirements" / "lock.txt"
HEADER = (
    "# Every package the project's venv holds, pinned (dist-info names: the ros wheels also carry egg-info\n"
    "# entries that pip freeze lists but no index serves). Regenerate with scripts/freeze_lock.py.\n"
)
# Not pinned here: pip is whatever `python3.11 -m venv` brings, and editable installs are our own code.
SKIP = {"pip"}


def canonical(name: str) -> str:
    """PEP 503 normalised project name, so `Foo_Bar` and `foo-bar` compare equal."""
    return re.sub(r"[-_.]+", "-", name).lower()


def _is_editable(dist: importlib.metadata.Distribution) -> bool:
    direct_url = json.loads(dist.read_text("direct_url.json") or "{}")
    return bool(direct_url.get("dir_info", {}).get("editable"))


def installed() -> dict[str, str]:
    """name -> version of every wheel-installed (.dist-info) distribution in this interpreter's environment."""
    found: dict[str, str] = {}
    for dist in importlib.metadata.distributions():
        path = getattr(dist, "_path", None)
        if path is None or not str(path).endswith(".dist-info"):
            continue
        name = canonical(dist.metadata["Name"])
        if name in SKIP or _is_editable(dist):
            continue
        found[name] = dist.version
    return found


def read_lock(path: pathlib.Path) -> dict[str, str]:
    pins: dict[str, str] = {}
    for number, raw in enumerate(path.read_text().splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        if "==" not in line:
            raise SystemExit(f"freeze_lock: {path}:{number}: '{raw}' is not pinned with ==")
        name, version = line.split("==", 1)
        pins[canonical(name)] = version.strip()
    return pins


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="compare instead of writing; exit 1 on a difference")
    parser.add_argument("--lock", type=pathlib.Path, default=LOCK)
    args = parser.parse_args(argv)

    have = installed()
    if not args.check:
        lines = [f"{name}=={version}" for name, version in sorted(have.items())]
        args.lock.write_text(HEADER + "\n".join(lines) + "\n")
        print(f"freeze_lock: wrote {len(lines)} pins to {args.lock}")
        return 0

    want = read_lock(args.lock)
    problems = [f"not in the lock: {n}=={have[n]}" for n in sorted(set(have) - set(want))]
    problems += [f"in the lock but not installed: {n}=={want[n]}" for n in sorted(set(want) - set(have))]
    problems += [f"version differs: {n} lock {want[n]}, installed {have[n]}"
                 for n in sorted(set(want) & set(have)) if want[n] != have[n]]
    for problem in problems:
        print(f"freeze_lock: {problem}")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
