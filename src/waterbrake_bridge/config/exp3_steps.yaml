# Experiment III (thesis Sec. 7.3): as Experiment I, at 1500 rpm shaft speed. Dwell times as in
# exp1_steps.yaml (project choice; the thesis gives none).
name: exp3
description: Experiment III, thesis Sec. 7.3 - 1500 rpm, 300 -> 400 -> 300 -> 500 -> 300 N*m
speed_rpm: 1500
segments:
  - {type: step, torque: 300, dwell: 60, phase: "base 300 N*m"}
  - {type: step, torque: 400, dwell: 40, phase: "step up to 400 N*m"}
  - {type: step, torque: 300, dwell: 40, phase: "back to 300 N*m"}
  - {type: step, torque: 500, dwell: 40, phase: "step up to 500 N*m"}
  - {type: step, torque: 300, dwell: 40, phase: "back to 300 N*m (end)"}
