<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hmm_recognizer</name>
  <version>0.1.0</version>
  <description>Gaussian hidden Markov model movement recognizer (ROS-free core on hmmlearn, and ROS 2 node).</description>
  <maintainer email="maintainers@movrec.invalid">movrec maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>movement_common</exec_depend>
  <exec_depend>movement_ros</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <!-- hmmlearn has no rosdep key: listed in the repository's requirements.txt, which the README's Jazzy pip
       step installs (a venv with system site packages), and ros2_ws/setup.sh here -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
