<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>fjr</name>
  <version>0.1.0</version>
  <description>
    Flexible joint robot plant node and unified vibration-suppression/compliance controller node for
    ROS 2 Jazzy, written in Rust (ros2-client on RustDDS), with an offline simulator (fjr).
  </description>
  <maintainer email="maintainers@fjr-robotics.example">fjr maintainers</maintainer>
  <license>Apache-2.0</license>

  <url type="repository">https://github.com/fjr-robotics/fjr</url>

  <!-- The message types the nodes speak on the wire (they are serde structs in fjr_msgs, so these are
       run-time dependencies for tools such as `ros2 topic echo`, not build dependencies). -->
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <!-- launch/paper.launch.{py,xml,yaml} -->
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>launch_xml</exec_depend>
  <exec_depend>launch_yaml</exec_depend>
  <exec_depend>ros2launch</exec_depend>

  <export>
    <build_type>ament_cargo</build_type>
  </export>
</package>
