# Propeller-law sweep (thesis Sec. 5.9, Tables 5.3-5.4): M = C_p * omega^2, C_p = 0.01467
# N*m/(rad/s)^2, over 1100-1900 rpm (193-577 N*m). The brake follows the measured engine speed;
# the speed set-point (speed_rpm) holds each linearisation point of Table 5.4 for 20 s (its
# snapshot instant) and moves between them in 20 s ramps.
name: propeller_sweep
description: Propeller law sweep 1100 -> 1900 rpm through the points of Table 5.4
segments:
  - {type: propeller, C_p: 0.01467, duration: 20, speed_rpm: 1100, phase: "No1 1100 rpm"}
  - {type: propeller, C_p: 0.01467, duration: 20, speed_rpm: [1100, 1300], phase: "ramp to 1300 rpm"}
  - {type: propeller, C_p: 0.01467, duration: 20, speed_rpm: 1300, phase: "No2 1300 rpm"}
  - {type: propeller, C_p: 0.01467, duration: 20, speed_rpm: [1300, 1500], phase: "ramp to 1500 rpm"}
  - {type: propeller, C_p: 0.01467, duration: 20, speed_rpm: 1500, phase: "No3 1500 rpm (nominal)"}
  - {type: propeller, C_p: 0.01467, duration: 20, speed_rpm: [1500, 1700], phase: "ramp to 1700 rpm"}
  - {type: propeller, C_p: 0.01467, duration: 20, speed_rpm: 1700, phase: "No4 1700 rpm"}
  - {type: propeller, C_p: 0.01467, duration: 20, speed_rpm: [1700, 1900], phase: "ramp to 1900 rpm"}
  - {type: propeller, C_p: 0.01467, duration: 20, speed_rpm: 1900, phase: "No5 1900 rpm"}
