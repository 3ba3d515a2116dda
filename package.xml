<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>carruthers_ros</name>
  <version>0.1.0</version>
  <description>Ground-segment node set that schedules Carruthers Geocorona Observatory operations with deep reinforcement learning: constraint inputs, scheduler (MaskablePPO training and Monte Carlo rollout), validators, and an MCAP audit trail.</description>
  <maintainer email="carruthers-ros@example.org">carruthers_ros maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>action_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <!-- launch/carruthers_launch.py (a real ROS 2 install; the PyPI wheels have no launch). -->
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>carruthers_interfaces</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-astropy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- Not in rosdep's base keys: installed from PyPI by scripts/setup.sh (requirements.txt). -->
  <exec_depend>python3-gymnasium-pip</exec_depend>
  <exec_depend>python3-stable-baselines3-pip</exec_depend>
  <exec_depend>python3-sb3-contrib-pip</exec_depend>
  <exec_depend>python3-torch</exec_depend>
  <exec_depend>python3-mcap-pip</exec_depend>
  <exec_depend>python3-mcap-ros2-support-pip</exec_depend>
  <exec_depend>python3-dust-extinction-pip</exec_depend>
  <!-- The CP-SAT planner (planners/cpsat.py). -->
  <exec_depend>python3-ortools-pip</exec_depend>
  <!-- Rollouts and training sweeps past one machine (drl/cluster.py, drl/sweep.py). -->
  <exec_depend>python3-ray-pip</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>python3-rosbags-pip</test_depend>
  <test_depend>python3-flake8</test_depend>
  <test_depend>python3-pydocstyle</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
