# Virtual-sensor propeller test (thesis Sec. 2.6): propeller law M = C_p*omega^2 over 1100-1900 rpm
# (Table 5.3), ICE only.
# ICE only already (controller none): the run is its own ICE-only baseline.
schema: lambda-testbed/experiment
version: 1
name: virtual_sensor_propeller
title: "Virtual sensor, propeller-law sweep 1100-1900 rpm"
thesis: "Sec. 2.6, Table 5.3"
load_profile: propeller_sweep.yaml
speed_rpm: 1100
controller: {type: none}
virtual_sensor: {estimator: four_input}
plant: {seed: 3, noise: true}
time: {accelerated: true, rate: 4.0}
graph: processes
baseline: false
