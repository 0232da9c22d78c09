<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>toe_study</name>
  <version>0.1.0</version>
  <description>The toe-stiffness study's published data (conditions, survey, spatiotemporal tables, toe curves) and the comparison of model predictions with it. ROS-free.</description>
  <maintainer email="dev@toetune.invalid">ToeTune developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-pandas</exec_depend>
  <exec_depend>python3-openpyxl</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
