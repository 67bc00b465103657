# The simulated graph, one container per node, sharing the host's loopback-only DDS
# (network_mode: host + ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST keeps discovery on this host).
x-node: &node
  image: lambda-testbed
  build: {context: .., dockerfile: docker/Dockerfile}
  network_mode: host
  ipc: host
  environment:
    ROS_AUTOMATIC_DISCOVERY_RANGE: LOCALHOST
    LAMBDA_TESTBED_DOMAIN_ID: "42"

services:
  plant_sim:
    <<: *node
    command: ["ros2", "run", "lambda_plant_sim", "plant_sim", "--ros-args", "-p", "accelerated:=false"]
  virtual_sensor:
    <<: *node
    command: ["ros2", "run", "lambda_virtual_sensor", "virtual_sensor"]
  mu_controller:
    <<: *node
    command: ["ros2", "run", "lambda_mu_controller", "mu_controller", "--ros-args",
              "--params-file", "/ws/install/share/lambda_mu_controller/config/mu_controller_1600rpm.yaml",
              "-p", "autostart:=true"]
  waterbrake_bridge:
    <<: *node
    command: ["ros2", "run", "waterbrake_bridge", "waterbrake_bridge", "--ros-args",
              "-p", "profile_file:=exp1_steps.yaml", "-p", "autostart:=true"]
  recorder:
    <<: *node
    command: ["ros2", "run", "lambda_experiments", "recorder", "--ros-args", "-p", "output_dir:=/ws/bags/compose_run"]
    volumes: ["../bags:/ws/bags"]
