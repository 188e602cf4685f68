#!/usr/bin/env bash
# Run every benchmark bench/*.py in the ROS environment; each prints its own table. Fails if any fails.
set -uo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
shopt -s nullglob
benches=(bench/*.py)
if [[ ${#benches[@]} -eq 0 ]]; then
  echo "run_bench: no benchmarks in bench/ yet"
  exit 0
fi
failed=()
for bench in "${benches[@]}"; do
  echo "=== $bench"
  scripts/with_ros.sh python "$bench" || failed+=("$bench")
done
if [[ ${#failed[@]} -gt 0 ]]; then
  echo "run_bench: failed: ${failed[*]}" >&2
  exit 1
fi
