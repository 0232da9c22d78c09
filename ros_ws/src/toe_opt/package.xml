<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>toe_opt</name>
  <version>0.1.0</version>
  <description>Toe-joint stiffness by hybrid trajectory optimisation of 7- and 9-link planar walkers (CasADi + IPOPT), and the optimizer node that serves stiffness setpoints.</description>
  <maintainer email="dev@toetune.invalid">ToeTune developers</maintainer>
  <license>Apache-2.0</license>

  <depend>rclpy</depend>
  <depend>toe_msgs</depend>
  <depend>builtin_interfaces</depend>
  <depend>std_msgs</depend>
  <depend>geometry_msgs</depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>toe_study</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- pip-only (rosdep keys from the python "pip" installer): casadi ships IPOPT + MUMPS -->
  <exec_depend>python3-casadi-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
