# Experiment I load profile for simulation (thesis Sec. 7.1): 1600 rpm, 300 -> 400 -> 300 -> 500
# -> 300 N*m. The plant simulator starts in the 300 N*m equilibrium, so the base dwell is short;
# 30 s per level is enough for the turbocharger (time constant ~1-2 s) and the governor to settle.
# The bench profile with longer dwell times is waterbrake_bridge's exp1_steps.yaml.
name: exp1_sim
description: Experiment I (simulation dwell times) - 1600 rpm, 300 -> 400 -> 300 -> 500 -> 300 N*m
speed_rpm: 1600
segments:
  - {type: step, torque: 300, dwell: 15, phase: "base 300 N*m"}
  - {type: step, torque: 400, dwell: 30, phase: "step up to 400 N*m"}
  - {type: step, torque: 300, dwell: 30, phase: "back to 300 N*m"}
  - {type: step, torque: 500, dwell: 30, phase: "step up to 500 N*m"}
  - {type: step, torque: 300, dwell: 25, phase: "back to 300 N*m (end)"}
