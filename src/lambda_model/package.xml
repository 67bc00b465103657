<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>lambda_model</name>
  <version>0.1.0</version>
  <description>Mean-value model of the CAT 3176B hybrid test bed (thesis Ch. 2-5): physics, steady state, linearisation, identification. No ROS imports.</description>
  <maintainer email="lambda-testbed@example.org">lambda-testbed developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-control</exec_depend>
  <exec_depend>python3-slycot</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
