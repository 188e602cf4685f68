"""One table of the latest result of every benchmark in bench/RESULTS.md (what `make bench` ends with).

Each bench_*.py appends its own section (heading with its name and date, the machine, a markdown table). This takes
the newest section of each and prints their rows as one table, with the bench and date it came from, and appends
that table to RESULTS.md as a "summary" section. Nothing is measured here: every figure comes from a run.
"""
from __future__ import annotations

import argparse
import datetime
import os
import pathlib
import platform
import re

RESULTS = pathlib.Path(__file__).resolve().parent / "RESULTS.md"
HEADING = re.compile(r"^#{2,3} (bench_\w+)\.py\W+(\d{4}-\d{2}-\d{2} \d{2}:\d{2})")


def latest_sections(text: str) -> dict[str, tuple[str, list[str], list[list[str]]]]:
    """bench name -> (date, header, rows of its first table) for the newest section of each bench."""
    found: dict[str, tuple[str, list[str], list[list[str]]]] = {}
    name = date = None
    header: list[str] = []
    rows: list[list[str]] = []
    in_table = done = False

    def flush():
        if name and rows:
            found[name] = (date, header, rows)

    for line in text.splitlines():
        m = HEADING.match(line)
        if m:
            flush()
            name, date, rows, in_table, done = m.group(1), m.group(2), [], False, False
            continue
        if name is None or done:
            continue
        if line.startswith("|"):
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            if not in_table:
                in_table, header = True, cells
            elif not all(set(c) <= set("-: ") for c in cells):
                rows.append(cells)
        elif in_table:
            done = True  # first table only
    flush()
    return found


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--no-write", action="store_true", help="print only, do not append to bench/RESULTS.md")
    args = parser.parse_args()
    if not RESULTS.exists():
        print(f"{RESULTS} does not exist: run the benchmarks first (make bench)")
        return 1
    sections = latest_sections(RESULTS.read_text())
    if not sections:
        print(f"no benchmark sections in {RESULTS}")
        return 1
    lines = ["| bench | date (UTC) | case | result | notes |", "|---|---|---|---:|---|"]
    for name in sorted(sections):
        date, header, rows = sections[name]
        for cells in rows:
            cells = (cells + [""] * len(header))[:max(len(header), 3)]
            if len(cells) == 3:
                result = cells[1]
            else:  # several value columns (median, p99, ...): name each
                result = "; ".join(f"{h} {v}" for h, v in zip(header[1:-1], cells[1:-1]))
            lines.append(f"| {name} | {date} | {cells[0]} | {result} | {cells[-1]} |")
    table = "\n".join(lines)
    print(table)
    if not args.no_write:
        now = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M")
        machine = f"{platform.machine()}, {os.cpu_count()} cores, {platform.system()} {platform.release()}"
        with RESULTS.open("a") as stream:
            stream.write(f"\n## summary of the latest runs, {now} UTC\nMachine: {machine}\n\n{table}\n")
        print(f"appended to {RESULTS}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
