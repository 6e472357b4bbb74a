# agent: one plane's planning agent. The library (no DDS, no threads, no clock of its own) is the
# per-plane logic that the one-process simulator and the wingswarm-agent executable both drive;
# the swarm's scenario file and each plane's setup live beside it.

add_library(wingswarm_planning_agent STATIC src/planning_agent.cpp src/swarm_config.cpp
  src/run_folder.cpp src/agent_log.cpp)
add_library(wingswarm::planning_agent ALIAS wingswarm_planning_agent)
target_include_directories(wingswarm_planning_agent PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(wingswarm_planning_agent PUBLIC wingswarm::core
  PRIVATE Threads::Threads wingswarm::warnings)

wingswarm_add_gtest(NAME agent_planning_agent_test LABEL unit TIMEOUT 600
  SOURCES tests/planning_agent_test.cpp LIBS wingswarm::planning_agent)
wingswarm_add_gtest(NAME agent_swarm_config_test LABEL unit
  SOURCES tests/swarm_config_test.cpp LIBS wingswarm::planning_agent)

# The executable: the agent as a DDS participant, in real time or lockstep.
add_library(wingswarm_agent_node STATIC src/agent_node.cpp)
target_include_directories(wingswarm_agent_node PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(wingswarm_agent_node PUBLIC wingswarm::planning_agent wingswarm::dds
  PRIVATE Threads::Threads wingswarm::warnings)
add_executable(wingswarm-agent main.cpp)
target_link_libraries(wingswarm-agent PRIVATE wingswarm_agent_node CLI11::CLI11 wingswarm::warnings)
wingswarm_add_gtest(NAME agent_network_model_test LABEL unit
  SOURCES tests/network_model_test.cpp LIBS wingswarm::planning_agent)
