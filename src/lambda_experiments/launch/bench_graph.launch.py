"""The laboratory test bed: CAN gateway, virtual sensor, mu-controller, water-brake bridge, recorder.

ros2 launch lambda_experiments bench_graph.launch.py [interface:=socketcan] [channel:=can0]
    [controller:=mu_controller_1600rpm.yaml] [profile:=exp1_steps.yaml] [bag:=bags/bench_run]
    [live_view:=true] [live_view_port:=8765]

Wall-clock time. The controller starts inactive unless autostart is set in its file; activate it
through its lifecycle services once the gateway reports every signal fresh. Parameters come from
config/graphs/bench_graph.yaml.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare


def generate_launch_description():
    """Return the bench graph."""
    graph = PathJoinSubstitution([FindPackageShare("lambda_experiments"), "config", "graphs", "bench_graph.yaml"])
    controller = PathJoinSubstitution(
        [FindPackageShare("lambda_mu_controller"), "config", LaunchConfiguration("controller")]
    )
    return LaunchDescription([
        DeclareLaunchArgument("interface", default_value="socketcan", description="python-can interface"),
        DeclareLaunchArgument("channel", default_value="can0", description="CAN channel"),
        DeclareLaunchArgument("controller", default_value="mu_controller_1600rpm.yaml",
                              description="controller parameter file in lambda_mu_controller/config"),
        DeclareLaunchArgument("profile", default_value="exp1_steps.yaml",
                              description="load profile in waterbrake_bridge/config"),
        DeclareLaunchArgument("bag", default_value="bags/bench_run", description="bag directory"),
        DeclareLaunchArgument("live_view", default_value="false",
                              description="stream the topics to Foxglove (WebSocket on 127.0.0.1)"),
        DeclareLaunchArgument("live_view_port", default_value="8765", description="live view's TCP port"),
        Node(package="lambda_experiments", executable="recorder", name="recorder",
             parameters=[graph, {"output_dir": LaunchConfiguration("bag")}]),
        Node(package="can_gateway", executable="can_gateway", name="can_gateway",
             parameters=[graph, {"interface": LaunchConfiguration("interface"),
                                 "channel": LaunchConfiguration("channel")}]),
        Node(package="lambda_virtual_sensor", executable="virtual_sensor", name="virtual_sensor",
             parameters=[graph]),
        Node(package="lambda_mu_controller", executable="mu_controller", name="mu_controller",
             parameters=[controller, graph]),
        Node(package="waterbrake_bridge", executable="waterbrake_bridge", name="waterbrake_bridge",
             parameters=[graph, {"profile_file": LaunchConfiguration("profile")}]),
        Node(package="lambda_experiments", executable="live_view", name="live_view",
             parameters=[{"port": LaunchConfiguration("live_view_port")}],
             condition=IfCondition(LaunchConfiguration("live_view"))),
    ])
