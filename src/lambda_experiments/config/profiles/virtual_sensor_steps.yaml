# Virtual-sensor step test (thesis Sec. 2.6): brake steps 100 -> 200 -> ... -> 500 N*m at 1600 rpm
# and back down in one step (the physical sensor's spike on load reduction).
name: virtual_sensor_steps
description: Sec. 2.6 step test - 1600 rpm, 100 -> 500 N*m in 100 N*m steps, then 500 -> 300 N*m
speed_rpm: 1600
segments:
  - {type: step, torque: 100, dwell: 15, phase: "100 N*m"}
  - {type: step, torque: 200, dwell: 20, phase: "200 N*m"}
  - {type: step, torque: 300, dwell: 20, phase: "300 N*m"}
  - {type: step, torque: 400, dwell: 20, phase: "400 N*m"}
  - {type: step, torque: 500, dwell: 20, phase: "500 N*m"}
  - {type: step, torque: 300, dwell: 20, phase: "down to 300 N*m"}
