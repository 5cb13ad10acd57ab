# Debian's ROS 1 message libraries (libsensor-msgs-dev and the roscpp_serialization, rostime and
# cpp_common it pulls in) as one imported target, RosMessages::RosMessages: the bag layer decodes
# ROS 1 messages with them (src/bag/messages.cc). Their own CMake configurations pull in catkin's
# Python templates, so the headers and libraries are found directly.
find_path(SENSOR_MSGS_INCLUDE_DIR sensor_msgs/Image.h)
find_path(ROSCPP_SERIALIZATION_INCLUDE_DIR ros/serialization.h)
set(_ros_libs)
foreach(_lib roscpp_serialization rostime cpp_common)
  find_library(ROS_LIB_${_lib} ${_lib})
  list(APPEND _ros_libs ROS_LIB_${_lib})
endforeach()
include(FindPackageHandleStandardArgs)
find_package_handle_standard_args(RosMessages REQUIRED_VARS SENSOR_MSGS_INCLUDE_DIR
                                  ROSCPP_SERIALIZATION_INCLUDE_DIR ${_ros_libs})
if(RosMessages_FOUND AND NOT TARGET RosMessages::RosMessages)
  add_library(RosMessages::RosMessages INTERFACE IMPORTED)
  set(_paths)
  foreach(_v IN LISTS _ros_libs)
    list(APPEND _paths ${${_v}})
  endforeach()
  set_target_properties(RosMessages::RosMessages PROPERTIES
    INTERFACE_INCLUDE_DIRECTORIES "${SENSOR_MSGS_INCLUDE_DIR};${ROSCPP_SERIALIZATION_INCLUDE_DIR}"
    INTERFACE_LINK_LIBRARIES "${_paths}")
endif()
