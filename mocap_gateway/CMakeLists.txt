# mocap_gateway: OptiTrack NatNet and VRPN streams to per-plane state on the DDS state topic.
# wingswarm_mocap: parsers, axis conversion, clock mapping and the state estimator (pure C++, no
# sockets or DDS: unit-tested and fuzzed). wingswarm_mocap_gateway: sockets, clients and DDS.

add_library(wingswarm_mocap STATIC
  src/axis_conversion.cpp
  src/clock_mapping.cpp
  src/echo_clock.cpp
  src/frame_timeline.cpp
  src/gateway_config.cpp
  src/natnet_protocol.cpp
  src/plane_state_estimator.cpp
  src/plane_trackers.cpp
  src/vrpn_protocol.cpp)
add_library(wingswarm::mocap ALIAS wingswarm_mocap)
target_include_directories(wingswarm_mocap PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(wingswarm_mocap PUBLIC wingswarm::core PRIVATE wingswarm::warnings)

add_library(wingswarm_mocap_gateway STATIC
  src/gateway.cpp
  src/natnet_client.cpp
  src/socket.cpp
  src/vrpn_client.cpp)
add_library(wingswarm::mocap_gateway ALIAS wingswarm_mocap_gateway)
target_link_libraries(wingswarm_mocap_gateway
  PUBLIC wingswarm::mocap wingswarm::dds spdlog::spdlog
  PRIVATE wingswarm::warnings)

add_executable(wingswarm-mocap main.cpp)
target_link_libraries(wingswarm-mocap PRIVATE wingswarm::mocap_gateway CLI11::CLI11
                      wingswarm::warnings)

if(WINGSWARM_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(WINGSWARM_BUILD_FUZZERS)
  add_subdirectory(fuzz)
endif()
