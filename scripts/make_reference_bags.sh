#!/usr/bin/env bash
# Regenerate bags/reference/: for each bundled specimen, a deep knee bend and a
# gait run of the specimen "as tested" -- the same specimen with perturbed
# ligament properties (knee_solver.core.specimen_variants: reference strains
# +/- 0.005 SD, stiffness log-SD 0.10, fixed seeds), run
# on the virtual rig and recorded through the noisy Optotrak camera. They are
# synthetic stand-ins for cadaver experiments, small enough to track in git
# (only the camera kinematics and the rig state are recorded).
#   scripts/make_reference_bags.sh [specimen ...]
#   ACTIVITIES="gait" scripts/make_reference_bags.sh ps_tka   # only some activities
# Seeds are fixed per specimen (ps_tka 101, cr_tka 102, natural 103, ps_tka_anatomic 104), so the
# specimens can be made one at a time or in parallel, each with its own
# ROS_DOMAIN_ID, with the same result.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$ROOT/scripts/setup.sh"
# shellcheck source=/dev/null
source "$ROOT/scripts/env.sh"
cd "$ROOT"
specimens=("$@")
[[ ${#specimens[@]} -gt 0 ]] || specimens=(ps_tka cr_tka natural ps_tka_anatomic)
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
mkdir -p bags/reference
failed=()
made=()
for specimen in "${specimens[@]}"; do
  # one fixed seed per specimen (variant draw and camera noise), so any subset regenerates the same bags
  case "$specimen" in
    ps_tka) seed=101 ;;
    cr_tka) seed=102 ;;
    natural) seed=103 ;;
    ps_tka_anatomic) seed=104 ;;
    *) echo "make_reference_bags: no seed for specimen '$specimen'" >&2; exit 2 ;;
  esac
  variant="$work/${specimen}_as_tested"
  python -m knee_solver.core.specimen_variants "$specimen" "$variant" --seed "$seed" --strain-sd 0.005 --stiffness-log-sd 0.10
  for activity in ${ACTIVITIES:-deep_knee_bend gait}; do
    # recorded outside the tree and moved in after the last run: the tracked bags stay in
    # place meanwhile, so no bag's software revision is marked dirty by the script itself
    out="$work/${specimen}_${activity}"
    if ros2 run kks_rig run_experiment --specimen "$variant" --activity "$activity" --seed "$seed" \
        --bag "$out" --compare-with none --record-topics /optotrak/kinematics /kks/rig_state /clock; then
      made+=("${specimen}_${activity}")
    else
      # a failed run is no reference: keep only its logs, under bags/ (not tracked)
      failed+=("${specimen}_${activity}")
      rm -rf "bags/${specimen}_${activity}.failed.logs" && mv "$out.logs" "bags/${specimen}_${activity}.failed.logs" 2>/dev/null || true
    fi
  done
done
for name in "${made[@]}"; do
  rm -rf "bags/reference/$name" && mv "$work/$name" "bags/reference/$name"
done
du -sh bags/reference/* 2>/dev/null || true
if [[ ${#failed[@]} -gt 0 ]]; then
  echo "make_reference_bags: failed (logs in bags/<name>.failed.logs/): ${failed[*]}" >&2
  exit 1
fi
