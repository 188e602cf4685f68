#!/usr/bin/env bash
# The whole pytest suite under tests/ in the ROS environment (make test runs this after the bootstrap).
# Arguments go to pytest (default: everything under tests/, see pytest.ini), e.g. scripts/run_tests.sh -k roundtrip.
set -uo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
# Tests never talk to DDS participants on other machines.
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
scripts/with_ros.sh python -m pytest "$@"
rc=$?
case $rc in
  0) ;;
  5) echo "run_tests: pytest collected no tests under tests/: treated as a failure" >&2 ;;
  *) echo "run_tests: pytest failed (exit code $rc)" >&2 ;;
esac
exit $rc
