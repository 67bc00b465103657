# Experiment III load profile for simulation (thesis Sec. 7.3): as Experiment I at 1500 rpm.
name: exp3_sim
description: Experiment III (simulation dwell times) - 1500 rpm, 300 -> 400 -> 300 -> 500 -> 300 N*m
speed_rpm: 1500
segments:
  - {type: step, torque: 300, dwell: 15, phase: "base 300 N*m"}
  - {type: step, torque: 400, dwell: 30, phase: "step up to 400 N*m"}
  - {type: step, torque: 300, dwell: 30, phase: "back to 300 N*m"}
  - {type: step, torque: 500, dwell: 30, phase: "step up to 500 N*m"}
  - {type: step, torque: 300, dwell: 25, phase: "back to 300 N*m (end)"}
