# Full-load torque of the CATERPILLAR 3176B, 448 kW at 2300 rpm - an ASSUMPTION (no curve in the
# thesis or at hand): flat at the rated-point torque 448 kW / 2300 rpm = 1860 N*m from 1200 to
# 2300 rpm (conservative: the real engine has some torque rise), linear down to 1300 N*m at low
# idle 700 rpm, constant 448 kW above rated speed to high idle 2500 rpm. Replace with the measured
# curve. Same table as waterbrake_bridge.limits.default_torque_curve().
speed_rpm: [700, 1200, 2300, 2400, 2500]
torque_Nm: [1300, 1860.0, 1860.0, 1782.5, 1711.2]
