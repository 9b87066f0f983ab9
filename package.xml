<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>harvester_sim</name>
  <version>0.1.0</version>
  <description>Live piezoelectric energy harvester on a flutter-prone pitch-plunge-flap aerofoil:
    the fifteen-state NFOM and the four-state NROM marched in real time by an rclpy node,
    MCAP logging, and the offline ROM-versus-FOM toolkit.</description>
  <maintainer email="maintainers@harvester-sim.invalid">harvester_sim maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- Every key below resolves with rosdep (ROS packages of Jazzy, rosdep/python.yaml).
       mcap itself has no rosdep key: mcap-ros2-support (a pip key) depends on it.
       numba is optional in the code (numpy fallbacks), declared for the speed. -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>mcap-ros2-support</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>python3-rosbags-pip</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
