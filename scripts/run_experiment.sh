#!/usr/bin/env bash
# The main job: set up (idempotently), then run a complete virtual experiment
# on the bundled default specimen: the solver, every controller, the camera,
# the experiment node and the recorder as separate processes; a deep knee
# bend; a summary and the bag's path. Options go to run_experiment, e.g.
#   scripts/run_experiment.sh --activity gait --seed 7
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$ROOT/scripts/setup.sh"
# shellcheck source=/dev/null
source "$ROOT/scripts/env.sh"
cd "$ROOT"
exec ros2 run kks_rig run_experiment "$@"
