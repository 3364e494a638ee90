<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>movrec_bringup</name>
  <version>0.1.0</version>
  <description>Launch file and parameter file of the movement recognition graph (ros2 launch movrec_bringup recognition.launch.py).</description>
  <maintainer email="maintainers@movrec.invalid">movrec maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>skeleton_source</exec_depend>
  <exec_depend>motion_detector</exec_depend>
  <exec_depend>dmp_recognizer</exec_depend>
  <exec_depend>hmm_recognizer</exec_depend>
  <exec_depend>movement_ros</exec_depend>   <!-- house_fusion -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
