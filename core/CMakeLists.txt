# core: pure algorithms (flight model, optimizer, controller, metrics). No DDS, threads, sockets
# or wall clock: time is an argument.

add_library(wingswarm_core STATIC
  src/aircraft.cpp
  src/airframe_contact.cpp
  src/flight_model.cpp
  src/frames.cpp
  src/geofence.cpp
  src/hoeffding.cpp
  src/integrator.cpp
  src/kkt_ldl.cpp
  src/metrics.cpp
  src/receding_horizon_controller.cpp
  src/scenario.cpp
  src/swarm_types.cpp
  src/trajectory.cpp
  src/trajectory_obstacle_map.cpp
  src/trajectory_optimizer.cpp
  src/trim.cpp
  src/tvlqr.cpp
  src/yaml_config.cpp)
add_library(wingswarm::core ALIAS wingswarm_core)
target_include_directories(wingswarm_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(wingswarm_core
  PUBLIC Eigen3::Eigen yaml-cpp PkgConfig::IPOPT fcl
  PRIVATE wingswarm::warnings PkgConfig::QHULL_R)
target_compile_definitions(wingswarm_core PRIVATE
  WINGSWARM_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config")
set_target_properties(wingswarm_core PROPERTIES POSITION_INDEPENDENT_CODE ON)
# The factorization's kernels have an AVX2 clone; without contraction into fused multiply-adds
# both clones round alike, so results do not depend on the processor (src/kkt_ldl.cpp).
set_source_files_properties(src/kkt_ldl.cpp PROPERTIES COMPILE_OPTIONS "-ffp-contract=off")

# One unit-test program per core unit: tests/<unit>_test.cpp.
foreach(unit IN ITEMS
    flight_model
    aircraft
    trim
    frames
    trajectory_obstacle_map
    trajectory_optimizer
    tvlqr
    scenario
    geofence
    airframe_contact
    receding_horizon_controller
    metrics
    hoeffding
    kkt_ldl)
  wingswarm_add_gtest(NAME core_${unit}_test LABEL unit
    SOURCES tests/${unit}_test.cpp LIBS wingswarm::core)
endforeach()

wingswarm_add_benchmark(NAME core_flight_model_bench
  SOURCES bench/flight_model_bench.cpp LIBS wingswarm::core)
wingswarm_add_benchmark(NAME core_trajectory_optimizer_bench
  SOURCES bench/trajectory_optimizer_bench.cpp LIBS wingswarm::core)
