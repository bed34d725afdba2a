#!/usr/bin/env bash
# Set up (idempotently) and run the whole test suite: pytest over tests/ and
# every package's own test/ directory. Extra arguments go to pytest, e.g.
#   scripts/test.sh -m "not slow"      scripts/test.sh tests/test_ros2_cli.py -x
# Exit status is pytest's, except that "no tests collected" counts as failure.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$ROOT/scripts/setup.sh"
# shellcheck source=/dev/null
source "$ROOT/scripts/env.sh"
cd "$ROOT"
status=0
python -m pytest "$@" || status=$?
if [[ $status -eq 5 ]]; then
  echo "kneesim test: pytest collected no tests; that is a failure." >&2
  exit 1
fi
exit $status
