<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>diseil_ros</name>
  <version>0.1.0</version>
  <description>DISEIL: a ROS 2 teaching station for sample-efficient interactive imitation learning.</description>
  <maintainer email="diseil@example.org">diseil_ros maintainers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>ament_cmake_python</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>

  <depend>std_msgs</depend>
  <depend>sensor_msgs</depend>
  <depend>builtin_interfaces</depend>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>rosidl_default_runtime</exec_depend>
  <!-- Keys checked against ros/rosdistro rosdep/python.yaml (commit 000730dc). -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-sklearn</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-pydantic</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-pil</exec_depend>
  <exec_depend>python3-opencv</exec_depend>
  <exec_depend>python3-shapely</exec_depend>
  <exec_depend>python3-pygame</exec_depend>
  <exec_depend>python3-uvicorn</exec_depend>
  <exec_depend>python3-websockets</exec_depend>
  <exec_depend>python3-openai-pip</exec_depend>
  <!-- No rosdep key exists for these; scripts/setup.sh pip-installs them with the pins of
       requirements.txt:
       - torch==2.13.0, alone and first: the CPU wheel. python3-pytorch-pip is an
         end-of-life alias, and a bare `pip install torch` pulls a multi-GB CUDA build;
       - rosbags, mcap, mcap-ros2-support (the bags), setproctitle (node process names),
         starlette (the teacher station);
       - mujoco==3.3.7 and robosuite==1.5.2 (Lift, Wipe, Door: robosuite with no deps,
         its mink dependency pins numpy<2), gymnasium, pymunk and gym-pusht==0.1.8 (Push-T,
         with no deps: it asks for the GUI opencv-python). -->

  <test_depend>ament_cmake_pytest</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>python3-selenium</test_depend>

  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
