# rc_gateway: one plane's commands to calibrated pulse widths, sent as MSP v2 frames to the
# Arduino PPM relay (firmware/ppm_relay). The relay's decoder, failsafe and PPM schedule are plain
# C++11 in firmware/ppm_relay/src/rc_shared: the sketch compiles those files, and so does this
# build (wingswarm_rc_shared), so the host tests run exactly the code that runs on the chip.

set(rc_shared_dir ${CMAKE_CURRENT_SOURCE_DIR}/firmware/ppm_relay/src)

# The firmware's shared code, built for the host.
add_library(wingswarm_rc_shared STATIC
  ${rc_shared_dir}/rc_shared/crc8_dvb_s2.cpp
  ${rc_shared_dir}/rc_shared/msp.cpp
  ${rc_shared_dir}/rc_shared/rc_frame.cpp
  ${rc_shared_dir}/rc_shared/failsafe.cpp
  ${rc_shared_dir}/rc_shared/ppm_schedule.cpp
  ${rc_shared_dir}/rc_shared/ppm_relay.cpp)
add_library(wingswarm::rc_shared ALIAS wingswarm_rc_shared)
target_include_directories(wingswarm_rc_shared PUBLIC ${rc_shared_dir})
target_link_libraries(wingswarm_rc_shared PRIVATE wingswarm::warnings)
set_target_properties(wingswarm_rc_shared PROPERTIES POSITION_INDEPENDENT_CODE ON)

# The gateway's testable parts: calibration, settings, serial port, link health, the control
# cycle, its real-time runner and its DDS side.
add_library(wingswarm_rc STATIC
  src/channel_map.cpp
  src/gateway_settings.cpp
  src/link_monitor.cpp
  src/rc_gateway.cpp
  src/serial_port.cpp
  src/gateway_runner.cpp
  src/dds_link.cpp)
add_library(wingswarm::rc ALIAS wingswarm_rc)
target_include_directories(wingswarm_rc PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(wingswarm_rc
  PUBLIC wingswarm::rc_shared wingswarm::core wingswarm::dds Threads::Threads
  PRIVATE wingswarm::warnings)

add_executable(rc_gateway main.cpp)
target_link_libraries(rc_gateway PRIVATE wingswarm::rc CLI11::CLI11 spdlog::spdlog wingswarm::warnings)

add_executable(rc_calibrate calibrate_main.cpp)
target_link_libraries(rc_calibrate PRIVATE wingswarm::rc CLI11::CLI11 wingswarm::warnings)

# Tests: the shared firmware code, the gateway's parts, and the gateway against a relay played
# by the shared firmware code through a pseudo-terminal pair.
wingswarm_add_gtest(NAME rc_msp_test LABEL unit
  SOURCES tests/msp_test.cpp LIBS wingswarm::rc_shared)
wingswarm_add_gtest(NAME rc_msp_corruption_test LABEL unit
  SOURCES tests/msp_corruption_test.cpp LIBS wingswarm::rc_shared)
wingswarm_add_gtest(NAME rc_failsafe_test LABEL unit
  SOURCES tests/failsafe_test.cpp LIBS wingswarm::rc_shared)
wingswarm_add_gtest(NAME rc_ppm_schedule_test LABEL unit
  SOURCES tests/ppm_schedule_test.cpp LIBS wingswarm::rc_shared)
wingswarm_add_gtest(NAME rc_ppm_relay_test LABEL unit
  SOURCES tests/ppm_relay_test.cpp LIBS wingswarm::rc_shared)
wingswarm_add_gtest(NAME rc_relay_loop_test LABEL unit
  SOURCES tests/relay_loop_test.cpp LIBS wingswarm::rc_shared)
wingswarm_add_gtest(NAME rc_channel_map_test LABEL unit
  SOURCES tests/channel_map_test.cpp LIBS wingswarm::rc)
wingswarm_add_gtest(NAME rc_gateway_settings_test LABEL unit
  SOURCES tests/gateway_settings_test.cpp LIBS wingswarm::rc)
wingswarm_add_gtest(NAME rc_gateway_test LABEL unit
  SOURCES tests/rc_gateway_test.cpp LIBS wingswarm::rc)
wingswarm_add_gtest(NAME rc_pty_link_test LABEL integration TIMEOUT 120
  SOURCES tests/pty_link_test.cpp LIBS wingswarm::rc util)
wingswarm_add_gtest(NAME rc_dds_link_test LABEL integration TIMEOUT 120
  SOURCES tests/dds_link_test.cpp LIBS wingswarm::rc util)

# The shared sources are compiled into the fuzzer itself so that they get its coverage
# instrumentation (a linked library would be built without it).
wingswarm_add_fuzzer(NAME rc_msp_decoder_fuzz SECONDS 60
  SOURCES fuzz/msp_decoder_fuzz.cpp
          ${rc_shared_dir}/rc_shared/crc8_dvb_s2.cpp
          ${rc_shared_dir}/rc_shared/msp.cpp
          ${rc_shared_dir}/rc_shared/rc_frame.cpp
          ${rc_shared_dir}/rc_shared/failsafe.cpp
          ${rc_shared_dir}/rc_shared/ppm_relay.cpp)
if(TARGET rc_msp_decoder_fuzz)
  target_include_directories(rc_msp_decoder_fuzz PRIVATE ${rc_shared_dir})
  # Seed inputs (reference example, acknowledgement, garbage before frames) into its corpus.
  file(COPY ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus/ DESTINATION ${CMAKE_CURRENT_BINARY_DIR}/rc_msp_decoder_fuzz_corpus)
endif()
