# Model validation (thesis Sec. 3.11): ICE-only load steps at 1600 rpm on the nominal plant.
# Compare against a test-bed bag of the same profile with `compare`.
# ICE only already (controller none): the run is its own ICE-only baseline.
schema: lambda-testbed/experiment
version: 1
name: model_validation
title: "Model validation: ICE-only load steps, 1600 rpm"
thesis: "Sec. 3.11"
load_profile: ../profiles/model_validation_steps.yaml
speed_rpm: 1600
controller: {type: none}
virtual_sensor: {estimator: four_input}
plant: {seed: 4, noise: true}
time: {accelerated: true, rate: 4.0}
graph: processes
baseline: false
