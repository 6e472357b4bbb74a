# mocap_gateway tests. unit: parsers, estimator, conversions and config (no sockets, no DDS).
# integration: the real gateway process against test NatNet and VRPN servers on loopback, read
# back through a DDS reader.

set(mocap_test_defs
  WINGSWARM_MOCAP_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data"
  WINGSWARM_MOCAP_CONFIG_DIR="${CMAKE_CURRENT_SOURCE_DIR}/../config"
  WINGSWARM_MOCAP_FUZZ_SEEDS="${CMAKE_CURRENT_SOURCE_DIR}/../fuzz/seeds")

foreach(unit IN ITEMS natnet_protocol vrpn_protocol plane_state_estimator clock_mapping
                      axis_conversion plane_trackers gateway_config parser_corruption
                      frame_timeline echo_clock)
  wingswarm_add_gtest(NAME mocap_${unit}_test LABEL unit
    SOURCES ${unit}_test.cpp LIBS wingswarm::mocap)
  if(TARGET mocap_${unit}_test)
    target_include_directories(mocap_${unit}_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    target_compile_definitions(mocap_${unit}_test PRIVATE ${mocap_test_defs})
  endif()
endforeach()

foreach(source IN ITEMS natnet vrpn natnet_flood)
  wingswarm_add_gtest(NAME mocap_${source}_gateway_test LABEL integration TIMEOUT 120
    SOURCES ${source}_gateway_test.cpp gateway_test_support.cpp
    LIBS wingswarm::mocap_gateway Threads::Threads)
  if(TARGET mocap_${source}_gateway_test)
    target_include_directories(mocap_${source}_gateway_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    target_compile_definitions(mocap_${source}_gateway_test PRIVATE ${mocap_test_defs}
      WINGSWARM_MOCAP_EXECUTABLE="$<TARGET_FILE:wingswarm-mocap>")
    add_dependencies(mocap_${source}_gateway_test wingswarm-mocap)
  endif()
endforeach()
