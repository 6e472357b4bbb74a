# sim_world: the physical world for N planes. wingswarm-sim flies a swarm in one process in
# virtual time (box and search scenarios) or the trimmed demonstration flights of one plane.

add_library(wingswarm_sim_world STATIC src/swarm_simulator.cpp src/world.cpp
  src/demo_flight.cpp)
add_library(wingswarm::sim_world ALIAS wingswarm_sim_world)
target_include_directories(wingswarm_sim_world PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(wingswarm_sim_world PUBLIC wingswarm::core wingswarm::planning_agent
  PRIVATE wingswarm::dds Threads::Threads wingswarm::warnings)

add_executable(wingswarm-sim main.cpp)
# The world as a process: over DDS, or at the lab's interfaces (NatNet server, relays on ptys).
add_library(wingswarm_world_node STATIC src/world_node.cpp src/lab_io.cpp)
target_link_libraries(wingswarm_world_node PUBLIC wingswarm::sim_world wingswarm::dds
  wingswarm::mocap_gateway wingswarm::rc PRIVATE Threads::Threads util wingswarm::warnings)
add_executable(wingswarm-world world_main.cpp)
target_link_libraries(wingswarm-world PRIVATE wingswarm_world_node CLI11::CLI11 wingswarm::warnings)
target_link_libraries(wingswarm-sim PRIVATE wingswarm::sim_world CLI11::CLI11 wingswarm::warnings)

# Short flights run in CI (label scenario); the paper's 120 s runs over seeds 1-5 are behind
# scenario-long, which CI does not run.
wingswarm_add_gtest(NAME sim_world_swarm_simulator_test LABEL unit TIMEOUT 600
  SOURCES tests/swarm_simulator_test.cpp LIBS wingswarm::sim_world)
wingswarm_add_gtest(NAME sim_world_scenario_test LABEL scenario TIMEOUT 900
  SOURCES tests/scenario_test.cpp LIBS wingswarm::sim_world)
wingswarm_add_gtest(NAME sim_world_scenario_long_test LABEL scenario-long TIMEOUT 7200
  SOURCES tests/scenario_long_test.cpp LIBS wingswarm::sim_world)

# The simulated lab's Motive server and relays on real sockets and ptys.
wingswarm_add_gtest(NAME sim_world_lab_io_test LABEL integration TIMEOUT 60
  SOURCES tests/lab_io_test.cpp LIBS wingswarm_world_node)
if(TARGET sim_world_lab_io_test)
  target_compile_definitions(sim_world_lab_io_test PRIVATE
    WINGSWARM_LAB_SIM_DIR="${PROJECT_SOURCE_DIR}/config/lab-sim")
endif()
