<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>his</name>
  <version>0.1.0</version>
  <description>Pure-Python core of the motion-mode energy / active HIS stack, and the his command.</description>
  <maintainer email="his-maintainers@example.com">HIS maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- No rclpy: the core imports no ROS. These four are read as data: their .msg
       definitions (share/<pkg>/msg) go into the bags the core writes and reads. -->
  <exec_depend>his_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <!-- What the core imports, by rosdep key (pinned versions: requirements.txt) -->
  <exec_depend>python3-numpy</exec_depend>        <!-- numpy: everywhere -->
  <exec_depend>python3-scipy</exec_depend>        <!-- scipy: eigen problems, signals -->
  <exec_depend>python3-yaml</exec_depend>         <!-- yaml: every parameter file, metadata.yaml -->
  <exec_depend>python3-matplotlib</exec_depend>   <!-- matplotlib: his plot, his analyze -->
  <exec_depend>python3-tqdm</exec_depend>         <!-- tqdm: his nn progress -->
  <exec_depend>python3-sklearn</exec_depend>      <!-- sklearn (scikit-learn): NN training -->
  <exec_depend>python3-can</exec_depend>          <!-- can (python-can): rig CAN driver -->
  <!-- Imported by the core but without a rosdep key: pip dependencies, installed from
       requirements.txt (pinned) by tools/bootstrap.sh, listed in README.md
       "Dependencies". A ROS user installs them with
       `pip install -r requirements.txt` (or the names below at those versions):
         mcap, mcap-ros2-support  his.bag: MCAP storage writer and reader
         rosbags                  his.bag, his.scenarios: CDR (de)serialization
         control, slycot          his.control: H-infinity synthesis (hinfsyn)
         cvxpy, clarabel          his.control: LMI / SDP controller design
         cantools                 his.rig.drivers.can: DBC encoding of CAN frames -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
