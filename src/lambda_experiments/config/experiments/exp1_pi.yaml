# Experiment I with the PI baseline controller (same limits and safety as the mu-controller),
# for comparison runs against exp1_mu.
schema: lambda-testbed/experiment
version: 1
name: exp1_pi
title: "Experiment I: PI baseline, virtual-sensor feedback"
thesis: "Sec. 7.1 (comparison controller, not in the thesis)"
load_profile: ../profiles/exp1_sim.yaml
speed_rpm: 1600
controller: {type: pi, params_file: pi_baseline.yaml, feedback: virtual}
virtual_sensor: {estimator: four_input}
plant: {seed: 1, noise: true}
time: {accelerated: true, rate: 4.0}
graph: processes
record: {topics: contract}
baseline: true
