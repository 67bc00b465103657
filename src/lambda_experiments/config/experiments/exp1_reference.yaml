# The reference recordings in bags/ (scripts/make-reference-bags.sh): Experiment I with the
# 1600 rpm mu-controller and its ICE-only baseline, recording only the signals of Figs. 7.1-7.4
# (no virtual-sensor internals, diagnostics or /clock) with the test-bed signals at 50 Hz (the
# controller still runs at 100 Hz) so both bags stay small (< 5 MiB together).
schema: lambda-testbed/experiment
version: 1
name: exp1_reference
title: "Experiment I reference recording: mu-controller (1600 rpm design), virtual-sensor feedback"
thesis: "Sec. 7.1"
load_profile: ../profiles/exp1_sim.yaml
speed_rpm: 1600
controller: {type: mu, params_file: mu_controller_1600rpm.yaml, feedback: virtual}
virtual_sensor: {estimator: four_input}
plant: {seed: 1, noise: true, parameters: {publish_rate_hz: 50.0}}
time: {accelerated: true, rate: 4.0}
graph: processes
record:
  topics:
    - /testbed/joint_states
    - /testbed/intake/pressure
    - /testbed/exhaust/lambda
    - /testbed/exhaust/nox
    - /testbed/exhaust/opacity
    - /testbed/waterbrake/torque
    - /testbed/waterbrake/torque_setpoint
    - /testbed/em/command
    - /lambda/virtual
    - /lambda/reference
    - /sim/lambda_cylinder
baseline: true
window_s: 10.0
