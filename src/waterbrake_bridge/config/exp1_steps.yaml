# Experiment I (thesis Sec. 7.1): 1600 rpm, 300 N*m base load, steps to 400 N*m and back, then to
# 500 N*m and back. The thesis gives no dwell times ("enough time was given until a new equilibrium
# operating point had been reached"); 60 s for the initial settling and 40 s per level are this
# project's choice (the turbocharger settles in a few seconds, Fig. 7.3).
name: exp1
description: Experiment I, thesis Sec. 7.1 - 1600 rpm, 300 -> 400 -> 300 -> 500 -> 300 N*m
speed_rpm: 1600
segments:
  - {type: step, torque: 300, dwell: 60, phase: "base 300 N*m"}
  - {type: step, torque: 400, dwell: 40, phase: "step up to 400 N*m"}
  - {type: step, torque: 300, dwell: 40, phase: "back to 300 N*m"}
  - {type: step, torque: 500, dwell: 40, phase: "step up to 500 N*m"}
  - {type: step, torque: 300, dwell: 40, phase: "back to 300 N*m (end)"}
