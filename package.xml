<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>rudder_fd</name>
  <version>0.1.0</version>
  <description>
    Rudder (fin) fault detection for AUVs after the Sailfish-210 SVD-LSTM mixture-model method:
    tells which of four fins failed, the kind of fault, its level and the recovery action.
    Includes a six-degree-of-freedom AUV simulator with per-fin fault injection.
  </description>
  <maintainer email="rudder_fd@example.org">rudder_fd developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- torch (pinned, CPU build), numba and rosbags have no rosdep keys we rely on:
       in a workspace, install them with pip from requirements-workspace.txt (README,
       "Installing into a ROS 2 Jazzy workspace"); requirements.txt is the self-contained
       set-up with the PyPI ROS wheels.
       test/test_package_xml.py checks this file against what the code imports. -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
