# Experiment I (thesis Sec. 7.1): the mu-controller designed for 1600 rpm (Ch. 6, plant of
# Sec. 5.8), feedback from the virtual sensor; load steps 300 -> 400 -> 300 -> 500 -> 300 N*m.
# The README's main job. Its ICE-only baseline (no EM assist) runs the same profile.
schema: lambda-testbed/experiment
version: 1
name: exp1_mu
title: "Experiment I: mu-controller (1600 rpm design), virtual-sensor feedback"
thesis: "Sec. 7.1, Figs. 7.1-7.4"
load_profile: ../profiles/exp1_sim.yaml
speed_rpm: 1600
controller: {type: mu, params_file: mu_controller_1600rpm.yaml, feedback: virtual}
virtual_sensor: {estimator: four_input}
plant: {seed: 1, noise: true}
time: {accelerated: true, rate: 50.0, lockstep: true}  # lock-step: deterministic; rate = at most
graph: composed  # all nodes in one process, in-process delivery (--graph processes: one each; same figures)
record: {topics: contract}
baseline: true
window_s: 10.0
