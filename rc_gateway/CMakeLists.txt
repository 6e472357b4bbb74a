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
# The rc_gateway executable on a pty and a DDS domain of the test's own (read back also by
# `wingswarm topic echo`).
wingswarm_add_gtest(NAME rc_gateway_process_test LABEL integration TIMEOUT 120
  SOURCES tests/gateway_process_test.cpp LIBS wingswarm::rc util)
if(TARGET rc_gateway_process_test)
  add_dependencies(rc_gateway_process_test rc_gateway wingswarm)
  target_compile_definitions(rc_gateway_process_test PRIVATE
    WINGSWARM_RC_GATEWAY="$<TARGET_FILE:rc_gateway>"
    WINGSWARM_TOOL="$<TARGET_FILE:wingswarm>"
    WINGSWARM_RC_CONFIG_DIR="${CMAKE_CURRENT_SOURCE_DIR}/config")
endif()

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

# Relay firmware in an AVR emulator
# rc_relay_emulator_test runs the compiled relay (build_avr.sh's ppm_relay.elf, what is flashed)
# in simavr as an 8 MHz ATmega328P. It needs avr-gcc and libsimavr, which scripts/setup.sh
# installs (gcc-avr avr-libc binutils-avr libsimavr-dev); without them it is left out, said so.
find_program(WINGSWARM_AVR_GXX avr-g++)
find_path(WINGSWARM_SIMAVR_INCLUDE_DIR sim_avr.h PATH_SUFFIXES simavr)
find_library(WINGSWARM_SIMAVR_LIBRARY simavr)
if(WINGSWARM_BUILD_TESTS)
  if(WINGSWARM_AVR_GXX AND WINGSWARM_SIMAVR_INCLUDE_DIR AND WINGSWARM_SIMAVR_LIBRARY)
    set(relay_dir ${CMAKE_CURRENT_SOURCE_DIR}/firmware/ppm_relay)
    set(relay_elf_dir ${CMAKE_CURRENT_BINARY_DIR}/ppm_relay_avr)
    # build_avr.sh compiles relay_main.cpp and every rc_shared/*.cpp: keep this list in step.
    set(relay_firmware_inputs
      ${CMAKE_CURRENT_SOURCE_DIR}/firmware/build_avr.sh
      ${relay_dir}/relay_main.cpp ${relay_dir}/relay_main.h ${relay_dir}/relay_config.h)
    foreach(unit crc8_dvb_s2 msp rc_frame failsafe ppm_schedule ppm_relay)
      list(APPEND relay_firmware_inputs ${rc_shared_dir}/rc_shared/${unit}.cpp
                                        ${rc_shared_dir}/rc_shared/${unit}.hpp)
    endforeach()
    list(APPEND relay_firmware_inputs ${rc_shared_dir}/rc_shared/relay_loop.hpp
                                      ${rc_shared_dir}/rc_shared/uart_baud.hpp)
    add_custom_command(
      OUTPUT ${relay_elf_dir}/ppm_relay.elf ${relay_elf_dir}/ppm_relay.hex
      COMMAND ${CMAKE_COMMAND} -E env BUILD_DIR=${relay_elf_dir}
              bash ${CMAKE_CURRENT_SOURCE_DIR}/firmware/build_avr.sh
      DEPENDS ${relay_firmware_inputs}
      COMMENT "avr-g++: the PPM relay firmware (ppm_relay.elf)"
      VERBATIM)
    add_custom_target(rc_ppm_relay_elf DEPENDS ${relay_elf_dir}/ppm_relay.elf)

    wingswarm_add_gtest(NAME rc_relay_emulator_test LABEL integration
      SOURCES tests/relay_emulator_test.cpp tests/emulated_relay.cpp
      LIBS wingswarm::rc_shared ${WINGSWARM_SIMAVR_LIBRARY})
    # simavr's C headers are not warning-clean C++: included as system headers.
    target_include_directories(rc_relay_emulator_test SYSTEM PRIVATE ${WINGSWARM_SIMAVR_INCLUDE_DIR})
    target_include_directories(rc_relay_emulator_test PRIVATE ${relay_dir})
    target_compile_definitions(rc_relay_emulator_test
      PRIVATE WINGSWARM_PPM_RELAY_ELF="${relay_elf_dir}/ppm_relay.elf")
    add_dependencies(rc_relay_emulator_test rc_ppm_relay_elf)
  else()
    message(WARNING "wingswarm: rc_relay_emulator_test left out: it needs avr-g++ and libsimavr "
                    "(apt-get install gcc-avr avr-libc binutils-avr libsimavr-dev, as "
                    "scripts/setup.sh does)")
  endif()
endif()
