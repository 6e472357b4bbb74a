# sim_world: the physical world for N planes. Until the swarm controller lands, its tool flies the
# trimmed demonstration flights of one plane.

add_executable(wingswarm-sim main.cpp src/demo_flight.cpp)
target_include_directories(wingswarm-sim PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(wingswarm-sim PRIVATE wingswarm::core CLI11::CLI11 wingswarm::warnings)
