<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hebi_description</name>
  <version>1.0.0</version>
  
  <description>ROS models for HEBI components</description>
  
  <maintainer email="chris@hebirobotics.com">Chris Bollinger</maintainer>
  <maintainer email="hariharan@hebirobotics.com">Hariharan Ravichandran</maintainer>

  <author email="hariharan@hebirobotics.com">Hariharan Ravichandran</author>
  
  <license>Apache License 2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>

  <exec_depend>joint_state_publisher_gui</exec_depend>
  <exec_depend>robot_state_publisher</exec_depend>
  <exec_depend>rviz2</exec_depend>
  <exec_depend>xacro</exec_depend>

  <test_depend>ament_lint_auto</test_depend>
  <test_depend>ament_lint_common</test_depend>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
