cmake_minimum_required(VERSION 3.16)
# The package has no C/C++ sources of its own, but rosidl compiles the typesupport
# libraries behind the generated Python interfaces.
project(diseil_ros C CXX)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(sensor_msgs REQUIRED)
find_package(builtin_interfaces REQUIRED)

file(GLOB _msg_files RELATIVE "${CMAKE_CURRENT_SOURCE_DIR}" "${CMAKE_CURRENT_SOURCE_DIR}/msg/*.msg")
file(GLOB _srv_files RELATIVE "${CMAKE_CURRENT_SOURCE_DIR}" "${CMAKE_CURRENT_SOURCE_DIR}/srv/*.srv")
list(SORT _msg_files)
list(SORT _srv_files)

rosidl_generate_interfaces(${PROJECT_NAME}
  ${_msg_files}
  ${_srv_files}
  DEPENDENCIES std_msgs sensor_msgs builtin_interfaces
)

# rosidl already installs a Python package named after the project (the generated
# msg/srv modules); the hand-written sources are copied beside them instead of
# calling ament_python_install_package, which would define a duplicate target.
# A development venv that imports the sources in place (pip install -e) turns this off.
option(DISEIL_INSTALL_PYTHON_SOURCES "install the diseil_ros Python sources" ON)
find_package(Python3 REQUIRED COMPONENTS Interpreter)
if(DISEIL_INSTALL_PYTHON_SOURCES)
  execute_process(
    COMMAND "${Python3_EXECUTABLE}" -c "import sysconfig; print(sysconfig.get_path('purelib', vars={'base': '', 'platbase': ''}).lstrip('/'))"
    OUTPUT_VARIABLE _py_site OUTPUT_STRIP_TRAILING_WHITESPACE)
  install(DIRECTORY diseil_ros/ DESTINATION "${_py_site}/diseil_ros"
    PATTERN "__pycache__" EXCLUDE)
endif()

install(DIRECTORY config DESTINATION share/${PROJECT_NAME})

# One executable per node where `ros2 run diseil_ros <node>` looks: <prefix>/lib/diseil_ros/.
foreach(NODE sim_bridge policy failure_monitor clusterer prescriber expert_relay coordinator)
  configure_file(cmake/node_entry.py.in "${CMAKE_CURRENT_BINARY_DIR}/nodes/${NODE}" @ONLY)
  install(PROGRAMS "${CMAKE_CURRENT_BINARY_DIR}/nodes/${NODE}" DESTINATION lib/${PROJECT_NAME})
endforeach()

ament_package()
