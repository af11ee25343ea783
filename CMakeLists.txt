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

# rosidl already installs a Python package named after the project (the generated msg/srv
# modules) through ament_python_install_package, so a second call for the hand-written
# sources would define a duplicate target; they are copied to the same destination instead,
# ament's PYTHON_INSTALL_DIR (lib/python3.X/site-packages under the install prefix), where
# colcon's environment hooks put them on PYTHONPATH. Installed after the generated package,
# the sources' __init__.py replaces rosidl's empty one.
# A development venv that imports the sources in place (pip install -e) turns this off.
option(DISEIL_INSTALL_PYTHON_SOURCES "install the diseil_ros Python sources" ON)
find_package(Python3 REQUIRED COMPONENTS Interpreter)
find_package(ament_cmake_python REQUIRED)
if(DISEIL_INSTALL_PYTHON_SOURCES)
  install(DIRECTORY diseil_ros/ DESTINATION "${PYTHON_INSTALL_DIR}/diseil_ros"
    PATTERN "__pycache__" EXCLUDE)
endif()

install(DIRECTORY config DESTINATION share/${PROJECT_NAME})

# One executable per node where `ros2 run diseil_ros <node>` looks: <prefix>/lib/diseil_ros/.
# The coordinator drives the graph, so its module is graph/coordinator.py; the rest are nodes/.
foreach(NODE sim_bridge policy failure_monitor clusterer prescriber expert_relay coordinator)
  if(NODE STREQUAL "coordinator")
    set(MODULE "graph.${NODE}")
  else()
    set(MODULE "nodes.${NODE}")
  endif()
  configure_file(cmake/node_entry.py.in "${CMAKE_CURRENT_BINARY_DIR}/nodes/${NODE}" @ONLY)
  install(PROGRAMS "${CMAKE_CURRENT_BINARY_DIR}/nodes/${NODE}" DESTINATION lib/${PROJECT_NAME})
endforeach()

# `colcon test` runs the pytest suite, one ctest per test folder (and one per top-level test
# file), so a part runs on its own: colcon test --ctest-args -R "pytest_(core|constraints)"
if(BUILD_TESTING)
  find_package(ament_cmake_pytest REQUIRED)
  file(GLOB _test_parts RELATIVE "${CMAKE_CURRENT_SOURCE_DIR}/test"
    "${CMAKE_CURRENT_SOURCE_DIR}/test/*")
  list(SORT _test_parts)
  foreach(_part ${_test_parts})
    set(_path "${CMAKE_CURRENT_SOURCE_DIR}/test/${_part}")
    if(IS_DIRECTORY "${_path}" AND NOT _part STREQUAL "__pycache__")
      set(_name "pytest_${_part}")
    elseif(_part MATCHES "^test_.*\\.py$")
      string(REGEX REPLACE "^test_(.*)\\.py$" "pytest_\\1" _name "${_part}")
    else()
      continue()
    endif()
    ament_add_pytest_test(${_name} "${_path}"
      WORKING_DIRECTORY "${CMAKE_CURRENT_SOURCE_DIR}"
      TIMEOUT 3600
      ENV ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST)
  endforeach()
endif()

ament_package()
