#!/usr/bin/env bash
# The main job from nothing: set-up (idempotent), then a simulated Experiment I end to end
# (thesis Sec. 7.1: mu-controller with virtual-sensor feedback and its ICE-only baseline,
# accelerated time, lock-step, the nodes composed in one process per run: `--graph processes`
# starts each node as its own process, with the same figures), and print where the report is.
#   scripts/run-experiment.sh [EXPERIMENT.yaml] [run options, e.g. -o reports --no-baseline]
# EXPERIMENT defaults to exp1_mu.yaml (lambda_experiments/config/experiments/).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
bash "$root/scripts/setup.sh"
# shellcheck disable=SC1091
. "$root/env.sh"
cd "$root"
experiment=${1:-exp1_mu.yaml}
[ $# -gt 0 ] && shift
exec "$root/install/lib/lambda_experiments/run" "$experiment" -o "$root/reports" "$@"
