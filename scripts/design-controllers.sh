#!/usr/bin/env bash
# The offline design pipeline of the shipped controllers (DESIGN.md): design models (linearised
# plant family + uncertainty weights, lambda_model design_model) -> mu-synthesis (synth) ->
# controller parameter files in src/lambda_mu_controller/config/, with their reports in
# docs/controllers/. Re-run after changing the plant or its parameters.
#   scripts/design-controllers.sh [--models]   (--models: also regenerate the design models, ~70 s)
# Choices: command limits [0, 0.2] V -- the EM only assists (lambda above lambda_ref is no emission
# problem; loading the engine to pull lambda down would raise NOx), 0.2 V = 489 N*m at DC, inside
# the 110 kW rating at 1500-1600 rpm; lambda_ref from the plant's equilibrium map (Sec. 6.3).
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
bash "$root/scripts/setup.sh"
# shellcheck disable=SC1091
. "$root/env.sh"
# paths relative to the repository: the reports name the files they were made from
cd "$root"
models="src/lambda_model/config/design_models"
config="src/lambda_mu_controller/config"
if [ "${1:-}" = "--models" ]; then
  for family in 1600 1500 propeller; do
    "$root/install/lib/lambda_model/design_model" --family "$family" --out "$models"
  done
fi
python -m lambda_model.reference_map -o "$config/lambda_ref_map_cat3176b.yaml"
for family in 1600 1500 propeller; do
  name=$family; [ "$family" = propeller ] || name=${family}rpm
  "$root/install/lib/lambda_mu_controller/synth" "$models/design_model_$family.yaml" \
    -o "$config/mu_controller_$name.yaml" --report-dir "docs/controllers/$name" \
    --cmd-min 0.0 --cmd-max 0.2 --rate-limit 1.0 --reference-map lambda_ref_map_cat3176b.yaml
done
