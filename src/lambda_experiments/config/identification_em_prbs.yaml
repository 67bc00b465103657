# Identification experiment of the electric motor (thesis Sec. 3.7.1), executed by the
# experiment runner; analysed afterwards with
#   identify BAG --input /sim/em/command_applied:effort[electric_motor] \
#            --output /testbed/joint_states:effort[electric_motor] --poles 3 --zeros 1
# (the input the plant simulator applied, stamped with the simulated time it took effect; identify
# then uses header stamps).  The runner's identify.input defaults to auto: that applied command when
# the bag holds it (simulation), else /testbed/em/command (the bench, where no simulator publishes
# /sim/em/command_applied: its entry in record_topics then records nothing).
#
# Schema (all fields required unless marked optional):
#   name              str    experiment name; the bag is recorded as bags/<name>-<timestamp>
#   speed_rpm         float  engine speed held by the speed governor during the run [rpm]
#   brake_setpoint_Nm float  water-brake torque set-point held during the run [N*m]
#   controller_active bool   optional, default false: the lambda controller must be inactive so the
#                            EM command is the open-loop PRBS (identification needs no feedback)
#   settle_s          float  optional, default 10: time at the operating point with the command at
#                            prbs.offset_V before the PRBS starts [s]; the recorded rest gives the
#                            equilibrium values of Eqs. 3.29-3.30
#   prbs:                    PRBS on the EM command (lambda_model.identification.prbs.prbs)
#     register_length int    shift-register length n; period (2**n - 1) * clock_period_s
#     clock_period_s  float  clock period T_c [s]; excited band 1/period ... 0.443/T_c Hz
#     amplitude_V     float  half the level difference [V]
#     offset_V        float  mid level [V]
#     seed            int    seed of the initial register state (reproducible signal)
#   duration_s        float  length of the PRBS part [s] (whole periods recommended)
#   record_topics     list   topics to record (names from lambda_common.contract)
#   optional, read by the experiment runner (`run identification_em_prbs.yaml`, see
#   lambda_experiments.experiment): title, thesis, description, target, can, load_profile (a brake
#   profile instead of the generated one-segment step; at least settle_s + duration_s long),
#   plant {seed, noise, uncertainty, parameters}, time {accelerated, rate}, graph, and
#   identify {input, output, poles, zeros, args} (default: input auto, the rest as above). The runner starts
#   recorder, water-brake bridge, plant simulator and prbs_source (no controller), then runs
#   identify on the PRBS part of the bag: report folder = bag/ + identify/model.yaml + report.md.
#   The plant takes a command at its next 10 ms step, up to a tick after the recorder logs it (more
#   often the faster simulated time runs); identified from /testbed/em/command that jitter biases the
#   zero of the fit by 3-12 %, from /sim/em/command_applied it does not (test_identification_end_to_end).
#
# Choices here: 8-bit register and 0.2 s clock give a 51 s period and a band of
# 0.02 ... 2.2 Hz (0.12 ... 14 rad/s) around the EM poles of Eq. 3.48 (0.58 and 2.3 rad/s);
# +/-0.05 V about 0.06 V is +/-122 N*m about 147 N*m of EM torque at DC (Eq. 3.48 gain 2443 N*m/V),
# inside the 110 kW motor's range at 1600 rpm, with the engine at 400 - 269 N*m or more. Four periods:
# half to fit, half to validate. Accuracy of this design against the measurement noise (offline
# Monte Carlo, bench/bench_identification_em_mc.py, 20 seeds): zero median 1.1 %, largest 2.5 %;
# poles 0.4 %; DC gain 0.1 % (at +/-0.02 V the zero was 2.6 % / 6.4 % off).
name: identification_em_prbs
speed_rpm: 1600.0
brake_setpoint_Nm: 400.0
controller_active: false
settle_s: 10.0
prbs:
  register_length: 8
  clock_period_s: 0.2
  amplitude_V: 0.05
  offset_V: 0.06
  seed: 1
duration_s: 204.0
plant: {seed: 1, noise: true}
time: {accelerated: true, rate: 2.0}
record_topics:
  - /testbed/em/command
  - /sim/em/command_applied
  - /testbed/joint_states
  - /testbed/waterbrake/torque
  - /testbed/waterbrake/torque_setpoint
  - /diagnostics
