"""Simulated test bed: plant simulator, virtual sensor, mu-controller, water-brake bridge, recorder.

ros2 launch lambda_experiments sim_graph.launch.py [accelerated:=true] [rate:=4.0]
    [controller:=mu_controller_1600rpm.yaml] [profile:=exp1_steps.yaml] [record:=true] [bag:=bags/run]
    [live_view:=true] [live_view_port:=8765]

Parameters come from config/graphs/sim_graph.yaml (one section per node); the arguments override
the few that change between runs. The experiment runner (``ros2 run lambda_experiments run``)
starts the same graph from an experiment file without launch.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare


def generate_launch_description():
    """Return the simulated graph."""
    graph = PathJoinSubstitution([FindPackageShare("lambda_experiments"), "config", "graphs", "sim_graph.yaml"])
    controller = PathJoinSubstitution(
        [FindPackageShare("lambda_mu_controller"), "config", LaunchConfiguration("controller")]
    )
    sim_time = {"use_sim_time": LaunchConfiguration("accelerated")}
    return LaunchDescription([
        DeclareLaunchArgument("accelerated", default_value="true", description="simulated time on /clock"),
        DeclareLaunchArgument("rate", default_value="4.0", description="simulated s per wall s"),
        DeclareLaunchArgument("controller", default_value="mu_controller_1600rpm.yaml",
                              description="controller parameter file in lambda_mu_controller/config"),
        DeclareLaunchArgument("profile", default_value="exp1_steps.yaml",
                              description="load profile in waterbrake_bridge/config"),
        DeclareLaunchArgument("record", default_value="true", description="record an MCAP bag"),
        DeclareLaunchArgument("bag", default_value="bags/sim_run", description="bag directory"),
        DeclareLaunchArgument("live_view", default_value="false",
                              description="stream the topics to Foxglove (WebSocket on 127.0.0.1)"),
        DeclareLaunchArgument("live_view_port", default_value="8765", description="live view's TCP port"),
        Node(package="lambda_experiments", executable="recorder", name="recorder",
             parameters=[graph, sim_time, {"output_dir": LaunchConfiguration("bag")}],
             condition=IfCondition(LaunchConfiguration("record"))),
        Node(package="lambda_virtual_sensor", executable="virtual_sensor", name="virtual_sensor",
             parameters=[graph, sim_time]),
        Node(package="lambda_mu_controller", executable="mu_controller", name="mu_controller",
             parameters=[controller, graph, sim_time]),
        Node(package="waterbrake_bridge", executable="waterbrake_bridge", name="waterbrake_bridge",
             parameters=[graph, sim_time, {"profile_file": LaunchConfiguration("profile")}]),
        Node(package="lambda_plant_sim", executable="plant_sim", name="plant_sim",
             parameters=[graph, {"accelerated": LaunchConfiguration("accelerated"),
                                 "rate_factor": LaunchConfiguration("rate")}]),
        Node(package="lambda_experiments", executable="live_view", name="live_view",
             parameters=[sim_time, {"port": LaunchConfiguration("live_view_port")}],
             condition=IfCondition(LaunchConfiguration("live_view"))),
    ])
