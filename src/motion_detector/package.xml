<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>motion_detector</name>
  <version>0.1.0</version>
  <description>Autotag-style motion detection on skeleton joints: segments movements and hands on the right-hand trajectory.</description>
  <maintainer email="maintainers@movrec.invalid">movrec maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>movement_common</exec_depend>
  <exec_depend>movement_interfaces</exec_depend>
  <exec_depend>movement_ros</exec_depend>
  <exec_depend>hmm_recognizer</exec_depend>  <!-- the default completion judge (completion_model), loaded at run time -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>

  <test_depend>movement_synthesis</test_depend>  <!-- synthesised recordings in the tests -->
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
