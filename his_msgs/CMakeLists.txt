cmake_minimum_required(VERSION 3.10)
project(his_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(diagnostic_msgs REQUIRED)

# Every interface file in msg/ and srv/ (paths relative to this directory, as
# rosidl_generate_interfaces wants them). CONFIGURE_DEPENDS re-globs at build
# time so an added or removed file is picked up without a manual reconfigure.
file(GLOB _his_msg_files RELATIVE "${CMAKE_CURRENT_SOURCE_DIR}" CONFIGURE_DEPENDS
  "${CMAKE_CURRENT_SOURCE_DIR}/msg/*.msg")
file(GLOB _his_srv_files RELATIVE "${CMAKE_CURRENT_SOURCE_DIR}" CONFIGURE_DEPENDS
  "${CMAKE_CURRENT_SOURCE_DIR}/srv/*.srv")
list(SORT _his_msg_files)
list(SORT _his_srv_files)
set(_his_interface_files ${_his_msg_files} ${_his_srv_files})
if(NOT _his_interface_files)
  message(FATAL_ERROR "his_msgs: no msg/*.msg or srv/*.srv files found")
endif()

rosidl_generate_interfaces(${PROJECT_NAME}
  ${_his_interface_files}
  DEPENDENCIES std_msgs builtin_interfaces diagnostic_msgs
)

ament_export_dependencies(rosidl_default_runtime)

ament_package()
