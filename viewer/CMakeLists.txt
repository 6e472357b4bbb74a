# viewer: `wingswarm-view`, a live 3-D view of the swarm in the browser (a read-only DDS
# participant) and the replay of run folders, served on localhost (docs/viewer.md).

find_package(nlohmann_json 3 REQUIRED)
pkg_check_modules(CPP_HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)

# The model of what the page shows, fed by DDS samples or a run folder; no sockets.
add_library(wingswarm_viewer STATIC
  src/swarm_view.cpp
  src/replay.cpp
  src/live_source.cpp
  src/view_server.cpp)
add_library(wingswarm::viewer ALIAS wingswarm_viewer)
target_include_directories(wingswarm_viewer PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(wingswarm_viewer
  PUBLIC wingswarm::core wingswarm::dds wingswarm::analysis wingswarm::planning_agent
  PRIVATE PkgConfig::CPP_HTTPLIB nlohmann_json::nlohmann_json Threads::Threads
          wingswarm::warnings)
# The page is served from the source tree (env WINGSWARM_VIEWER_WEB_DIR overrides), three.js from
# Debian's libjs-three (env WINGSWARM_THREE_DIR overrides).
target_compile_definitions(wingswarm_viewer PRIVATE
  WINGSWARM_VIEWER_WEB_DIR="${CMAKE_CURRENT_SOURCE_DIR}/web"
  WINGSWARM_THREE_DIR="/usr/share/javascript/three")

add_executable(wingswarm-view main.cpp)
target_link_libraries(wingswarm-view PRIVATE wingswarm::viewer CLI11::CLI11 wingswarm::warnings)

wingswarm_add_gtest(NAME viewer_swarm_view_test LABEL unit
  SOURCES tests/swarm_view_test.cpp LIBS wingswarm::viewer nlohmann_json::nlohmann_json)
# The server on a port of its own: silent clients, many connections, bad requests, live DDS.
wingswarm_add_gtest(NAME viewer_server_test LABEL integration TIMEOUT 300
  SOURCES tests/view_server_test.cpp LIBS wingswarm::viewer PkgConfig::CPP_HTTPLIB)
if(TARGET viewer_server_test)
  add_dependencies(viewer_server_test wingswarm-view)
  target_compile_definitions(viewer_server_test PRIVATE
    WINGSWARM_VIEW="$<TARGET_FILE:wingswarm-view>")
endif()
# Headless Chromium (Debian's chromium) on the page: a replay, a live 3-agent lockstep flight and
# its replay, an agent killed in a real-time flight, and a secure swarm (DDS Security).
if(WINGSWARM_BUILD_TESTS)
  pkg_check_modules(LIBPNG REQUIRED IMPORTED_TARGET libpng)  # the screenshots' decoder
endif()
wingswarm_add_gtest(NAME viewer_page_test LABEL network TIMEOUT 600
  SOURCES tests/page_test.cpp tests/headless_chromium.cpp
  LIBS wingswarm::viewer PkgConfig::LIBPNG PkgConfig::CPP_HTTPLIB nlohmann_json::nlohmann_json)
if(TARGET viewer_page_test)
  add_dependencies(viewer_page_test wingswarm-view wingswarm wingswarm-agent wingswarm-world)
  # The network tests' support: a domain and a folder of the test's own, fly options.
  target_include_directories(viewer_page_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/network)
  target_compile_definitions(viewer_page_test PRIVATE
    WINGSWARM_VIEW="$<TARGET_FILE:wingswarm-view>"
    WINGSWARM_AGENT="$<TARGET_FILE:wingswarm-agent>"
    WINGSWARM_WORLD="$<TARGET_FILE:wingswarm-world>")
endif()
