"""bench/_summary.py takes the newest section of each benchmark and the first table of it."""

import importlib.util
import pathlib

_PATH = pathlib.Path(__file__).resolve().parents[2] / "bench" / "_summary.py"
_spec = importlib.util.spec_from_file_location("bench_summary", _PATH)
summary = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(summary)

TEXT = """# Benchmark results

## bench_sim.py, 2026-12-14 02:55 UTC
Machine: x

| case | throughput | notes |
|---|---:|---|
| raw | 1 steps/s | old |

## bench_controller.py, 2026-12-14 03:14 UTC
| measurement | median | p99 | notes |
|---|---:|---:|---|
| tick | 239.2 us | 4462.8 us | min 129.5 us |

### bench_sim.py — 2026-12-14 03:11 UTC

| case | throughput | notes |
|---|---:|---|
| raw | 2 steps/s | new |

| second table | ignored | x |
|---|---|---|
| not | this | one |
"""


def test_newest_section_and_first_table_only():
    sections = summary.latest_sections(TEXT)
    assert set(sections) == {"bench_sim", "bench_controller"}
    date, header, rows = sections["bench_sim"]
    assert date == "2026-12-14 03:11" and rows == [["raw", "2 steps/s", "new"]]
    assert sections["bench_controller"][1] == ["measurement", "median", "p99", "notes"]
