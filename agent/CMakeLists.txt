# agent: one plane's planning agent. The library (no DDS, no threads, no clock of its own) is the
# per-plane logic that the one-process simulator and the wingswarm-agent executable both drive;
# the swarm's scenario file and each plane's setup live beside it.

add_library(wingswarm_planning_agent STATIC src/planning_agent.cpp src/swarm_config.cpp)
add_library(wingswarm::planning_agent ALIAS wingswarm_planning_agent)
target_include_directories(wingswarm_planning_agent PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(wingswarm_planning_agent PUBLIC wingswarm::core
  PRIVATE Threads::Threads wingswarm::warnings)

wingswarm_add_gtest(NAME agent_planning_agent_test LABEL unit TIMEOUT 600
  SOURCES tests/planning_agent_test.cpp LIBS wingswarm::planning_agent)
wingswarm_add_gtest(NAME agent_swarm_config_test LABEL unit
  SOURCES tests/swarm_config_test.cpp LIBS wingswarm::planning_agent)
