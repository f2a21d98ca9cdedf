<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>gpr_fusion</name>
  <version>0.1.0</version>
  <description>gpr-loc fusion: iSAM2 factor graph of IMU, wheel encoder and GPR velocity; publishes /odometry.</description>
  <maintainer email="dev@gpr-loc.invalid">gpr-loc developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>gpr_common</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-gtsam</exec_depend>
  <exec_depend>std_msgs</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
