# Experiment II (thesis Sec. 7.2): as Experiment I, but the controller is fed the physical
# exhaust lambda sensor (transport delay, lag, spikes on load reduction, Fig. 7.5).
schema: lambda-testbed/experiment
version: 1
name: exp2_mu_physical
title: "Experiment II: mu-controller, physical-sensor feedback"
thesis: "Sec. 7.2, Figs. 7.5-7.6"
load_profile: ../profiles/exp1_sim.yaml
speed_rpm: 1600
controller: {type: mu, params_file: mu_controller_1600rpm.yaml, feedback: physical}
virtual_sensor: {estimator: four_input}
plant: {seed: 1, noise: true}
time: {accelerated: true, rate: 4.0}
graph: processes
baseline: true
