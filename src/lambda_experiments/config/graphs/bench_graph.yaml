# Parameters of the bench graph (launch/bench_graph.launch.py). One section per node name.
can_gateway:
  ros__parameters:
    bitrate: 250000
    reference_torque: 1860.04   # CAT 3176B rated torque [N*m]; set the ECU's SPN 544 value
virtual_sensor:
  ros__parameters:
    estimator: four_input
    publish_rate_hz: 100.0
    # one estimate per gateway JointState (one per EEC1 frame, 20 ms), at its stamp, computed when it
    # arrives with the latest intake pressure (IC1 comes every 50 ms: waiting for the next one would
    # hold each estimate back by 0-50 ms)
    trigger: sample
    wait_for_pressure: false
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
