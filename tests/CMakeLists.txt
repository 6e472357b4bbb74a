# Tests that span processes: the swarm as separate DDS participants (label network: real
# processes, real DDS, real time; run one at a time).

# A rogue participant with its own trajectory type (same names, a larger bound).
set(rogue_gen ${CMAKE_CURRENT_BINARY_DIR}/rogue_generated)
file(MAKE_DIRECTORY ${rogue_gen})
add_custom_command(
  OUTPUT ${rogue_gen}/Trajectory.cxx ${rogue_gen}/TrajectoryPubSubTypes.cxx
         ${rogue_gen}/Trajectory.h ${rogue_gen}/TrajectoryPubSubTypes.h
  COMMAND ${FASTDDSGEN} -typeros2 -cs -replace -d ${rogue_gen}
          ${CMAKE_CURRENT_SOURCE_DIR}/network/rogue/Trajectory.idl
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/network/rogue/Trajectory.idl
  COMMENT "fastddsgen rogue Trajectory.idl"
  VERBATIM)
add_executable(rogue_participant network/rogue_participant.cpp
  ${rogue_gen}/Trajectory.cxx ${rogue_gen}/TrajectoryPubSubTypes.cxx)
target_include_directories(rogue_participant SYSTEM PRIVATE ${rogue_gen})
target_link_libraries(rogue_participant PRIVATE fastrtps fastcdr)
target_compile_options(rogue_participant PRIVATE -w)

wingswarm_add_gtest(NAME tests_distributed_flight_test LABEL network TIMEOUT 900
  SOURCES network/distributed_flight_test.cpp LIBS wingswarm::analysis wingswarm::sim_world)
if(TARGET tests_distributed_flight_test)
  add_dependencies(tests_distributed_flight_test wingswarm wingswarm-agent wingswarm-world
                   rogue_participant)
  target_compile_definitions(tests_distributed_flight_test PRIVATE
    WINGSWARM_TOOL="$<TARGET_FILE:wingswarm>"
    WINGSWARM_AGENT="$<TARGET_FILE:wingswarm-agent>"
    WINGSWARM_WORLD="$<TARGET_FILE:wingswarm-world>"
    WINGSWARM_ROGUE="$<TARGET_FILE:rogue_participant>")
endif()

wingswarm_add_gtest(NAME tests_netns_flight_test LABEL network TIMEOUT 900
  SOURCES network/netns_flight_test.cpp LIBS wingswarm::analysis)
if(TARGET tests_netns_flight_test)
  add_dependencies(tests_netns_flight_test wingswarm wingswarm-agent wingswarm-world)
  target_compile_definitions(tests_netns_flight_test PRIVATE
    WINGSWARM_TOOL="$<TARGET_FILE:wingswarm>"
    WINGSWARM_AGENT="$<TARGET_FILE:wingswarm-agent>"
    WINGSWARM_WORLD="$<TARGET_FILE:wingswarm-world>")
endif()

# DDS Security: the swarm with scripts/swarm_pki.sh's PKI, and intruders of every kind.
add_executable(secure_intruder network/secure_intruder.cpp)
target_link_libraries(secure_intruder PRIVATE wingswarm::dds wingswarm::warnings)
wingswarm_add_gtest(NAME tests_secure_flight_test LABEL network TIMEOUT 600
  SOURCES network/secure_flight_test.cpp LIBS wingswarm::analysis)
if(TARGET tests_secure_flight_test)
  add_dependencies(tests_secure_flight_test wingswarm-agent wingswarm-world secure_intruder)
  target_compile_definitions(tests_secure_flight_test PRIVATE
    WINGSWARM_AGENT="$<TARGET_FILE:wingswarm-agent>"
    WINGSWARM_WORLD="$<TARGET_FILE:wingswarm-world>"
    WINGSWARM_INTRUDER="$<TARGET_FILE:secure_intruder>"
    WINGSWARM_PKI_SCRIPT="${PROJECT_SOURCE_DIR}/scripts/swarm_pki.sh")
endif()

# Docker flight (docker_swarm.sh)
# The swarm in containers, 30 s box twice (no loss, 20 % plan loss); starts its own dockerd when
# none runs. Needs root and the Debian packages docker.io, docker-compose, mmdebstrap.
add_test(NAME tests_docker_flight_test
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/network/docker_flight_test.sh ${CMAKE_BINARY_DIR})
set_tests_properties(tests_docker_flight_test PROPERTIES
  LABELS network TIMEOUT 1200 RUN_SERIAL TRUE)

# The simulated lab: every real process of a flight (wingswarm-world --io lab, wingswarm-mocap,
# agents, rc_gateways) over NatNet, MSP on ptys and DDS.
wingswarm_add_gtest(NAME tests_lab_flight_test LABEL network TIMEOUT 600
  SOURCES network/lab_flight_test.cpp LIBS wingswarm::analysis wingswarm::sim_world)
if(TARGET tests_lab_flight_test)
  add_dependencies(tests_lab_flight_test wingswarm wingswarm-agent wingswarm-world
                   wingswarm-mocap rc_gateway)
  target_compile_definitions(tests_lab_flight_test PRIVATE
    WINGSWARM_TOOL="$<TARGET_FILE:wingswarm>"
    WINGSWARM_AGENT="$<TARGET_FILE:wingswarm-agent>"
    WINGSWARM_WORLD="$<TARGET_FILE:wingswarm-world>"
    WINGSWARM_MOCAP="$<TARGET_FILE:wingswarm-mocap>"
    WINGSWARM_RC_GATEWAY="$<TARGET_FILE:rc_gateway>")
endif()
