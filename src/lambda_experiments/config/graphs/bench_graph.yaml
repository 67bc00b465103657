# Parameters of the bench graph (launch/bench_graph.launch.py). One section per node name.
can_gateway:
  ros__parameters:
    bitrate: 250000
    reference_torque: 1860.04   # CAT 3176B rated torque [N*m]; set the ECU's SPN 544 value
virtual_sensor:
  ros__parameters:
    estimator: four_input
    publish_rate_hz: 100.0
    # the gateway publishes one JointState per CAN frame (EEC1, TC, EM feedback) with the same
    # stamp; the 'sample' trigger expects one complete sample per stamp, so the bench runs on the
    # timer trigger (the SIL-over-CAN test does the same)
    trigger: timer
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
