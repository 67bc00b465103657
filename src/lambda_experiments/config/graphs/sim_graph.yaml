# Parameters of the simulated graph (launch/sim_graph.launch.py). One section per node name.
plant_sim:
  ros__parameters:
    publish_rate_hz: 100.0
    seed: 1
    noise: true
    initial_speed_rpm: 1600.0
    initial_torque_nm: 300.0
virtual_sensor:
  ros__parameters:
    estimator: four_input
    publish_rate_hz: 100.0
mu_controller:
  ros__parameters:
    autostart: true
    feedback_topic: virtual
waterbrake_bridge:
  ros__parameters:
    publish_rate_hz: 50.0
    autostart: true
recorder:
  ros__parameters:
    compression: zstd
    flush_period_s: 0.5
