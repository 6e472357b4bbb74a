# Warning flags, sanitizers and test helpers shared by every wingswarm target.

add_library(wingswarm_warnings INTERFACE)
add_library(wingswarm::warnings ALIAS wingswarm_warnings)
target_compile_options(wingswarm_warnings INTERFACE
  -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor -Wold-style-cast -Wcast-align
  -Wunused -Woverloaded-virtual -Wnull-dereference -Wdouble-promotion -Wformat=2
  -Wimplicit-fallthrough)

if(WINGSWARM_SANITIZE)
  message(STATUS "wingswarm: building with -fsanitize=${WINGSWARM_SANITIZE}")
  add_compile_options(-fsanitize=${WINGSWARM_SANITIZE} -fno-omit-frame-pointer
                      -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${WINGSWARM_SANITIZE})
endif()

# wingswarm_add_gtest(NAME target LABEL unit|integration|network|scenario SOURCES ... LIBS ...)
# Builds one GoogleTest program and registers each of its tests with ctest under LABEL.
function(wingswarm_add_gtest)
  cmake_parse_arguments(ARG "" "NAME;LABEL;TIMEOUT" "SOURCES;LIBS" ${ARGN})
  if(NOT WINGSWARM_BUILD_TESTS)
    return()
  endif()
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 300)
  endif()
  add_executable(${ARG_NAME} ${ARG_SOURCES})
  target_link_libraries(${ARG_NAME} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main
                        wingswarm::warnings)
  if(TARGET wingswarm_${ARG_LABEL}_tests)
    add_dependencies(wingswarm_${ARG_LABEL}_tests ${ARG_NAME})
  endif()
  gtest_discover_tests(${ARG_NAME}
    TEST_PREFIX "${ARG_NAME}."
    DISCOVERY_MODE PRE_TEST
    PROPERTIES LABELS ${ARG_LABEL} TIMEOUT ${ARG_TIMEOUT}
    ENVIRONMENT "WINGSWARM_SOURCE_DIR=${PROJECT_SOURCE_DIR};WINGSWARM_BINARY_DIR=${PROJECT_BINARY_DIR}")
endfunction()

# wingswarm_add_benchmark(NAME target SOURCES ... LIBS ...)
function(wingswarm_add_benchmark)
  cmake_parse_arguments(ARG "" "NAME" "SOURCES;LIBS" ${ARGN})
  if(NOT WINGSWARM_BUILD_BENCHMARKS)
    return()
  endif()
  add_executable(${ARG_NAME} ${ARG_SOURCES})
  target_link_libraries(${ARG_NAME} PRIVATE ${ARG_LIBS} benchmark::benchmark wingswarm::warnings)
endfunction()

# wingswarm_add_fuzzer(NAME target SOURCES ... LIBS ... SECONDS n)
# A libFuzzer target (clang only), run by ctest under the label "fuzz" for a bounded time.
function(wingswarm_add_fuzzer)
  cmake_parse_arguments(ARG "" "NAME;SECONDS" "SOURCES;LIBS" ${ARGN})
  if(NOT WINGSWARM_BUILD_FUZZERS)
    return()
  endif()
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "WINGSWARM_BUILD_FUZZERS needs clang (CXX=clang++)")
  endif()
  if(NOT ARG_SECONDS)
    set(ARG_SECONDS 30)
  endif()
  add_executable(${ARG_NAME} ${ARG_SOURCES})
  target_compile_options(${ARG_NAME} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(${ARG_NAME} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(${ARG_NAME} PRIVATE ${ARG_LIBS})
  set(corpus ${CMAKE_CURRENT_BINARY_DIR}/${ARG_NAME}_corpus)
  file(MAKE_DIRECTORY ${corpus})
  add_test(NAME ${ARG_NAME}
           COMMAND ${ARG_NAME} -max_total_time=${ARG_SECONDS} -seed=1 -rss_limit_mb=2048 ${corpus})
  set_tests_properties(${ARG_NAME} PROPERTIES LABELS fuzz TIMEOUT 600)
  add_dependencies(wingswarm_fuzzers ${ARG_NAME})
endfunction()
