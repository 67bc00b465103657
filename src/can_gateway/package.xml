<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>can_gateway</name>
  <version>0.1.0</version>
  <description>CAN gateway between the test bed (J1939 engine and lab frames) and the topic contract.</description>
  <maintainer email="lambda-testbed@example.org">lambda-testbed developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>lambda_common</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>python3-can</exec_depend>
  <exec_depend>python3-cantools</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
