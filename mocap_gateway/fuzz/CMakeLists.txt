# libFuzzer targets, one per parser (clang, `fuzz` preset). The parser sources are compiled into
# each target so that libFuzzer's coverage instrumentation reaches them.

wingswarm_add_fuzzer(NAME mocap_natnet_fuzz SECONDS 30
  SOURCES natnet_fuzz.cpp ../src/natnet_protocol.cpp)
wingswarm_add_fuzzer(NAME mocap_vrpn_fuzz SECONDS 30
  SOURCES vrpn_fuzz.cpp ../src/vrpn_protocol.cpp)

foreach(target IN ITEMS mocap_natnet_fuzz mocap_vrpn_fuzz)
  target_include_directories(${target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../src)
  target_compile_features(${target} PRIVATE cxx_std_20)
endforeach()

# Seeds: the recorded Motive frame and a short valid VRPN stream.
file(COPY ${CMAKE_CURRENT_SOURCE_DIR}/../tests/data/mocapframe_packet_v3.bin
     DESTINATION ${CMAKE_CURRENT_BINARY_DIR}/mocap_natnet_fuzz_corpus)
file(COPY ${CMAKE_CURRENT_SOURCE_DIR}/seeds/vrpn_stream.bin
     DESTINATION ${CMAKE_CURRENT_BINARY_DIR}/mocap_vrpn_fuzz_corpus)
