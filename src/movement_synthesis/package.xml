<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>movement_synthesis</name>
  <version>0.1.0</version>
  <description>ROS-free synthesis of skeleton recordings (letters in the air, house scenes, everyday movements, shapes outside the vocabulary) and test fixtures, for tests, benchmarks and movrec make-bag; not needed on a robot.</description>
  <maintainer email="maintainers@movrec.invalid">movrec maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>movement_common</exec_depend>
  <exec_depend>python3-numpy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
