"""Every field and constant of the jumper_msgs interfaces is documented where it is declared."""

from __future__ import annotations

import pathlib

import pytest

PACKAGE = pathlib.Path(__file__).resolve().parents[2] / "jumper_msgs"
DEFINITIONS = sorted([*PACKAGE.glob("msg/*.msg"), *PACKAGE.glob("srv/*.srv")])


def test_all_interfaces_are_listed_for_generation():
    cmake = (PACKAGE / "CMakeLists.txt").read_text()
    assert DEFINITIONS, f"no .msg/.srv files under {PACKAGE}"
    for path in DEFINITIONS:
        assert f'"{path.relative_to(PACKAGE)}"' in cmake, f"{path.name} is not in rosidl_generate_interfaces"


@pytest.mark.parametrize("path", DEFINITIONS, ids=lambda p: p.name)
def test_every_declaration_has_a_comment(path):
    """A declaration counts as documented by a comment on its line or on the line just above it."""
    lines = path.read_text().splitlines()
    assert lines and lines[0].startswith("#"), f"{path.name} does not start with a description"
    undocumented = []
    for number, line in enumerate(lines, start=1):
        code = line.split("#", 1)[0].strip()
        if not code or code == "---":
            continue
        above = lines[number - 2].strip() if number >= 2 else ""
        if "#" not in line and not above.startswith("#"):
            undocumented.append(f"{path.name}:{number}: {code}")
    assert not undocumented, "undocumented declarations:\n" + "\n".join(undocumented)
