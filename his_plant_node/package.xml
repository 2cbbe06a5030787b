<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>his_plant_node</name>
  <version>0.1.0</version>
  <description>Simulated vehicle plant node: integrates a linear vehicle model on a road and publishes VehicleState, SuspensionMeasurement and /clock.</description>
  <maintainer email="his-maintainers@example.com">HIS maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>his</exec_depend>
  <exec_depend>his_msgs</exec_depend>
  <exec_depend>his_ros</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
