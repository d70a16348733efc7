<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>redelta_mujoco</name>
  <version>0.1.0</version>
  <description>
    The real closed-chain linkage of an n-arm redelta robot (upper arms, both rods of every
    parallelogram, platform, loop closure as equality constraints) simulated by MuJoCo: a plant
    that is not the controller's own model.  Pure Python, no rclpy.
  </description>
  <maintainer email="maintainers@redelta.dev">redelta maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>redelta_core</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <!-- Also needed, from PyPI (no rosdep key on Jazzy; requirements.txt pins it and
       docker/Dockerfile installs it): mujoco. -->

  <test_depend>python3-pytest</test_depend>
  <test_depend>redelta_lint</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
