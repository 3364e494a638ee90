<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>movrec</name>
  <version>0.1.0</version>
  <description>Command-line tools of the movement recognition workspace: train, evaluate, experiments, bags, launch.</description>
  <maintainer email="maintainers@movrec.invalid">movrec maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>movement_common</exec_depend>
  <exec_depend>movement_synthesis</exec_depend>  <!-- make-bag, the lab's scenes; not on a robot -->
  <exec_depend>dmp_recognizer</exec_depend>
  <exec_depend>hmm_recognizer</exec_depend>
  <exec_depend>skeleton_source</exec_depend>
  <exec_depend>motion_detector</exec_depend>
  <exec_depend>movement_ros</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
