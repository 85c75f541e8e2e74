# dpp_ros2_peer: the Fast DDS test peer. Built by scripts/build-ros2-peer.sh, which writes the
# ROS 2-style IDL (scripts/ros2_idl.py) and passes it as DPP_IDL; fastddsgen turns it into
# C++ types at build time.
cmake_minimum_required(VERSION 3.16)
project(dpp_ros2_peer CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

set(DPP_IDL "" CACHE FILEPATH "the ROS 2-style IDL file (scripts/ros2_idl.py)")
if(NOT EXISTS "${DPP_IDL}")
  message(FATAL_ERROR "DPP_IDL must name the IDL file that scripts/ros2_idl.py writes")
endif()

find_package(fastcdr REQUIRED)
find_package(fastrtps 2.9 REQUIRED)
find_program(FASTDDSGEN fastddsgen REQUIRED)

get_filename_component(IDL_NAME "${DPP_IDL}" NAME_WE)
set(GEN "${CMAKE_CURRENT_BINARY_DIR}/gen")
set(GENERATED
  "${GEN}/${IDL_NAME}.cxx" "${GEN}/${IDL_NAME}.h"
  "${GEN}/${IDL_NAME}PubSubTypes.cxx" "${GEN}/${IDL_NAME}PubSubTypes.h")
add_custom_command(
  OUTPUT ${GENERATED}
  COMMAND "${CMAKE_COMMAND}" -E make_directory "${GEN}"
  COMMAND "${FASTDDSGEN}" -replace -d "${GEN}" "${DPP_IDL}"
  DEPENDS "${DPP_IDL}"
  COMMENT "fastddsgen ${DPP_IDL}")

add_executable(dpp_ros2_peer peer.cpp ${GENERATED})
target_include_directories(dpp_ros2_peer PRIVATE "${GEN}")
target_link_libraries(dpp_ros2_peer PRIVATE fastrtps fastcdr)
