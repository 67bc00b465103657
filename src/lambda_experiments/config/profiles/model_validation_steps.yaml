# Model-validation run (thesis Sec. 3.11): load steps at 1600 rpm with an ICE-only engine, to
# compare the simulated p_im, N_tc and lambda with a test-bed recording of the same profile
# (`compare` on the two bags).
name: model_validation_steps
description: Sec. 3.11 model validation - 1600 rpm, 200 -> 400 -> 200 -> 500 -> 200 N*m
speed_rpm: 1600
segments:
  - {type: step, torque: 200, dwell: 15, phase: "200 N*m"}
  - {type: step, torque: 400, dwell: 25, phase: "400 N*m"}
  - {type: step, torque: 200, dwell: 25, phase: "back to 200 N*m"}
  - {type: step, torque: 500, dwell: 25, phase: "500 N*m"}
  - {type: step, torque: 200, dwell: 25, phase: "back to 200 N*m"}
