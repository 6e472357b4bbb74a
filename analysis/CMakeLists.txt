# analysis: `wingswarm report` (the paper's figures and tables from run folders, rendered by
# report/render_report.py with matplotlib) and `wingswarm paper` (the paper's simulation study).

add_library(wingswarm_analysis STATIC
  src/csv_table.cpp
  src/run_folder_reader.cpp
  src/run_analysis.cpp
  src/json_writer.cpp
  src/chain_latency.cpp
  src/child_process.cpp
  src/report_writer.cpp
  src/paper_study.cpp
  src/swarm_launcher.cpp
  src/slurm_study.cpp
  src/surface_steps.cpp
  src/netlab.cpp
  src/network_sweep.cpp
  src/topic_tool.cpp)
add_library(wingswarm::analysis ALIAS wingswarm_analysis)
target_include_directories(wingswarm_analysis PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(wingswarm_analysis
  PUBLIC wingswarm::core wingswarm::sim_world
  PRIVATE wingswarm::dds wingswarm::rc wingswarm::warnings)
# The renderer is found in the source tree (env WINGSWARM_REPORT_SCRIPT overrides).
target_compile_definitions(wingswarm_analysis PRIVATE
  WINGSWARM_ANALYSIS_DIR="${CMAKE_CURRENT_SOURCE_DIR}"
  WINGSWARM_LAB_SIM_DIR="${PROJECT_SOURCE_DIR}/config/lab-sim")

add_executable(wingswarm main.cpp)
target_link_libraries(wingswarm PRIVATE wingswarm::analysis CLI11::CLI11 wingswarm::warnings)
# `wingswarm fly` starts these from the build tree (and `wingswarm view` runs wingswarm-view).
add_dependencies(wingswarm wingswarm-agent wingswarm-world wingswarm-view wingswarm-mocap rc_gateway)

wingswarm_add_gtest(NAME analysis_csv_table_test LABEL unit
  SOURCES tests/csv_table_test.cpp LIBS wingswarm::analysis)
wingswarm_add_gtest(NAME analysis_json_writer_test LABEL unit
  SOURCES tests/json_writer_test.cpp LIBS wingswarm::analysis)
wingswarm_add_gtest(NAME analysis_run_folder_reader_test LABEL unit
  SOURCES tests/run_folder_reader_test.cpp LIBS wingswarm::analysis)
wingswarm_add_gtest(NAME analysis_chain_latency_test LABEL unit
  SOURCES tests/chain_latency_test.cpp LIBS wingswarm::analysis wingswarm::rc)
if(TARGET analysis_chain_latency_test)
  target_compile_definitions(analysis_chain_latency_test PRIVATE
    WINGSWARM_LAB_SIM_DIR="${PROJECT_SOURCE_DIR}/config/lab-sim")
endif()
# Flies short simulated flights, then runs the wingswarm program on them.
wingswarm_add_gtest(NAME analysis_report_test LABEL integration TIMEOUT 600
  SOURCES tests/report_test.cpp LIBS wingswarm::analysis)
wingswarm_add_gtest(NAME analysis_paper_study_test LABEL integration TIMEOUT 600
  SOURCES tests/paper_study_test.cpp LIBS wingswarm::analysis)
# Starts a one-node Slurm cluster of its own (munge, slurmctld, slurmd from Debian's packages).
wingswarm_add_gtest(NAME analysis_slurm_study_test LABEL integration TIMEOUT 900
  SOURCES tests/slurm_study_test.cpp LIBS wingswarm::analysis)
# `wingswarm topic` against the real mocap gateway (fed by a test NatNet server) and a real
# distributed flight, each process its own DDS participant.
wingswarm_add_gtest(NAME analysis_topic_tool_test LABEL integration TIMEOUT 180
  SOURCES tests/topic_tool_test.cpp ${PROJECT_SOURCE_DIR}/mocap_gateway/tests/gateway_test_support.cpp
  LIBS wingswarm::analysis wingswarm::mocap_gateway Threads::Threads)
if(TARGET analysis_topic_tool_test)
  target_include_directories(analysis_topic_tool_test PRIVATE
    ${PROJECT_SOURCE_DIR}/mocap_gateway/tests)
  add_dependencies(analysis_topic_tool_test wingswarm-mocap)
  target_compile_definitions(analysis_topic_tool_test PRIVATE
    WINGSWARM_MOCAP_EXECUTABLE="$<TARGET_FILE:wingswarm-mocap>")
endif()
foreach(test IN ITEMS analysis_report_test analysis_paper_study_test analysis_slurm_study_test
                      analysis_topic_tool_test)
  if(TARGET ${test})
    add_dependencies(${test} wingswarm)
    target_compile_definitions(${test} PRIVATE WINGSWARM_TOOL="$<TARGET_FILE:wingswarm>")
  endif()
endforeach()
