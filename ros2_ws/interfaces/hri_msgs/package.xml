<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>hri_msgs</name>
  <version>2.0.0</version>
  <description>IdsList of ros4hri's hri_msgs (ROS 2, 2.0.0), generated here because PyPI has no hri_msgs; ROS 2 installs use the system package.</description>
  <maintainer email="maintainers@movrec.invalid">movrec maintainers</maintainer>
  <license>BSD</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <depend>std_msgs</depend>
  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
