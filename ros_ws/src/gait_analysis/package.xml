<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>gait_analysis</name>
  <version>0.1.0</version>
  <description>Gait events from motion-capture and force-plate bags, spatiotemporal analysis and preference statistics.</description>
  <maintainer email="dev@toetune.invalid">ToeTune developers</maintainer>
  <license>Apache-2.0</license>

  <depend>rclpy</depend>
  <depend>toe_msgs</depend>
  <depend>builtin_interfaces</depend>
  <depend>std_msgs</depend>
  <depend>geometry_msgs</depend>
  <exec_depend>toe_opt</exec_depend>
  <exec_depend>toe_study</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-pandas</exec_depend>
  <exec_depend>python3-openpyxl</exec_depend>
  <exec_depend>python3-statsmodels</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- pip-only (rosdep keys from the python "pip" installer) -->
  <exec_depend>python3-rosbags-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
