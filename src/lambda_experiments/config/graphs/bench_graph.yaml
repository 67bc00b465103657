# Parameters of the bench graph (launch/bench_graph.launch.py). One section per node name.
can_gateway:
  ros__parameters:
    bitrate: 250000
    reference_torque: 1860.04   # CAT 3176B rated torque [N*m]; set the ECU's SPN 544 value
virtual_sensor:
  ros__parameters:
    estimator: four_input
    publish_rate_hz: 100.0
    # one estimate per gateway JointState (one per EEC1 frame, 20 ms), at its stamp: replayable from
    # the bag; each waits for the next intake-pressure sample (IC1, 50 ms)
    trigger: sample
mu_controller:
  ros__parameters:
    autostart: false            # activate through the lifecycle services at the bench
    feedback_topic: virtual
waterbrake_bridge:
  ros__parameters:
    publish_rate_hz: 50.0
    autostart: false            # start through ~/start (std_srvs/Trigger)
recorder:
  ros__parameters:
    compression: zstd
    flush_period_s: 0.5
