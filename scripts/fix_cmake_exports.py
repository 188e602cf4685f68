"""Fix 2 for building against the ROS 2 wheels: point their exported CMake files at this interpreter.

The ros-jazzy-* wheels are built in a manylinux container, and their `share/**/*Export.cmake` files keep that
container's Python include dir (/opt/python/cp311-cp311/include/python3.11) and its numpy include dir as
INTERFACE_INCLUDE_DIRECTORIES. CMake refuses imported targets whose include dirs do not exist, so building any
interface package against the venv fails until those two paths name this venv's interpreter and numpy.

Run with the venv's python: `.venv/bin/python scripts/fix_cmake_exports.py .venv`. Rewriting is idempotent (a
fixed file no longer matches), and the script fails if any build-machine path is left behind.
"""

from __future__ import annotations

import argparse
import pathlib
import re
import sys
import sysconfig

# The manylinux interpreters live under /opt/python/cpXY-cpXY[m]/; match any of them, not only 3.11's, so a
# wheel rebuilt elsewhere in that family is caught too.
_PYTHON_INCLUDE = re.compile(r"/opt/python/cp3\d+-cp3\d+m?/include/python3\.\d+m?")
_NUMPY_INCLUDE = re.compile(r"/opt/python/cp3\d+-cp3\d+m?/lib/python3\.\d+/site-packages/numpy/(?:_core/|core/)?include")
_LEFTOVER = re.compile(r"/opt/python/cp3\d+")


def rewrite(text: str, python_include: str, numpy_include: str) -> str:
    """Return `text` with the build machine's include paths replaced by ours."""
    # numpy first: its path also starts with the interpreter prefix but is not the include pattern.
    text = _NUMPY_INCLUDE.sub(numpy_include, text)
    return _PYTHON_INCLUDE.sub(python_include, text)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("venv", type=pathlib.Path, help="the virtual environment whose share/ holds the exports")
    args = parser.parse_args(argv)

    import numpy  # the venv's numpy: its headers are what the generated Python typesupport compiles against

    python_include = sysconfig.get_paths()["include"]
    numpy_include = numpy.get_include()
    for needed, what in ((python_include, "Python headers"), (numpy_include, "numpy headers")):
        if not pathlib.Path(needed).is_dir():
            print(f"fix_cmake_exports: {what} directory {needed} does not exist", file=sys.stderr)
            return 1

    share = args.venv / "share"
    if not share.is_dir():
        print(f"fix_cmake_exports: {share} does not exist (is {args.venv} the ROS venv?)", file=sys.stderr)
        return 1

    changed = 0
    leftovers = []
    for path in sorted(share.glob("**/*Export.cmake")):
        text = path.read_text()
        fixed = rewrite(text, python_include, numpy_include)
        if fixed != text:
            path.write_text(fixed)
            changed += 1
        if _LEFTOVER.search(fixed):
            leftovers.append(path)
    if leftovers:
        names = ", ".join(str(p) for p in leftovers[:3])
        print(f"fix_cmake_exports: unknown build-machine paths remain in {len(leftovers)} files: {names}",
              file=sys.stderr)
        return 1
    print(f"fix_cmake_exports: rewrote {changed} exported CMake files to {python_include} and {numpy_include}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
