#!/usr/bin/env bash
# Re-make the reference recordings in bags/ from exp1_reference.yaml (Experiment I with the
# mu-controller and its ICE-only baseline, simulated, accelerated) -- see bags/README.md.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
bash "$root/scripts/setup.sh"
# shellcheck disable=SC1091
. "$root/env.sh"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"$root/install/lib/lambda_experiments/run" exp1_reference.yaml -o "$tmp"
report=$(ls -d "$tmp"/exp1_reference-*)
rm -rf "$root/bags/exp1_mu" "$root/bags/exp1_ice_only"
cp -r "$report/bag" "$root/bags/exp1_mu"
cp -r "$report/baseline_bag" "$root/bags/exp1_ice_only"
cp "$report/summary.md" "$root/bags/exp1_summary.md"
sed -i -e "s|$tmp/exp1_reference-[^/]*/||g" -e "s|$root/||g" -e "/^## Figures/,\$d" "$root/bags/exp1_summary.md"
du -sh "$root/bags"/exp1_*
