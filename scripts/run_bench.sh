#!/usr/bin/env bash
# Run benchmarks in the ROS environment; each prints its own table. Fails if any fails.
# Arguments: the benchmark files to run (default: every bench/*.py; files starting with _ are helpers, skipped).
set -uo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
shopt -s nullglob
if [[ $# -gt 0 ]]; then
  benches=("$@")
else
  benches=()
  for bench in bench/*.py; do
    [[ "$(basename "$bench")" == _* ]] || benches+=("$bench")
  done
fi
if [[ ${#benches[@]} -eq 0 ]]; then
  echo "run_bench: no benchmarks in bench/ yet"
  exit 0
fi
failed=()
for bench in "${benches[@]}"; do
  [[ -f "$bench" ]] || { echo "run_bench: $bench does not exist" >&2; failed+=("$bench"); continue; }
  echo "=== $bench"
  scripts/with_ros.sh python "$bench" || failed+=("$bench")
done
if [[ ${#failed[@]} -gt 0 ]]; then
  echo "run_bench: failed: ${failed[*]}" >&2
  exit 1
fi
# one table of every benchmark's latest figures (appended to bench/RESULTS.md as a summary section)
echo "=== summary"
scripts/with_ros.sh python bench/_summary.py
