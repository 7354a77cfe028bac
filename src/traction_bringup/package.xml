<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>traction_bringup</name>
  <version>0.1.0</version>
  <description>Composition root: the `traction` command, scenarios and graph configurations.</description>
  <maintainer email="traction@example.org">Traction control team</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>traction_plant</exec_depend>
  <exec_depend>traction_estimator</exec_depend>
  <exec_depend>traction_controller</exec_depend>
  <exec_depend>traction_monitor</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>traction_msgs</exec_depend>
  <exec_depend>traction_contract</exec_depend>
  <exec_depend>traction_runtime</exec_depend>

  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>python3-distributed-pip</exec_depend>
  <exec_depend>python3-foxglove-sdk-pip</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-rich</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
