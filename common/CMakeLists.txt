# navsafe::common — the simulation core (no DDS, no threads of its own).

# Generated protobuf code lives in the build tree.
set(NAVSAFE_PROTO_DIR ${CMAKE_CURRENT_SOURCE_DIR}/proto)
navsafe_protobuf_library(navsafe_proto
  PROTO_DIR ${NAVSAFE_PROTO_DIR}
  PROTOS ${NAVSAFE_PROTO_DIR}/navsafe/config.proto
         ${NAVSAFE_PROTO_DIR}/navsafe/scenario.proto
         ${NAVSAFE_PROTO_DIR}/navsafe/record.proto)
add_library(navsafe::proto ALIAS navsafe_proto)

# navsafe::base — what every part may use without the simulation core:
# Status, whole-file I/O (file_io.h) and the process helper
# (child_process.h). No protobuf, no DDS.
add_library(navsafe_base STATIC
  src/status.cpp
  src/file_io.cpp
  src/child_process.cpp)
add_library(navsafe::base ALIAS navsafe_base)
target_include_directories(navsafe_base PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_compile_options(navsafe_base PRIVATE ${NAVSAFE_WARNINGS})
set_target_properties(navsafe_base PROPERTIES POSITION_INDEPENDENT_CODE ON)

add_library(navsafe_common STATIC
  src/env_fingerprint.cpp
  src/rng.cpp
  src/model.cpp
  src/static_world.cpp
  src/guidance.cpp
  src/map_loader.cpp
  src/lidar.cpp
  src/pedestrians.cpp
  src/zones.cpp
  src/rewards.cpp
  src/observation.cpp
  src/scenario.cpp
  src/crowd_suite.cpp
  src/env.cpp
  src/vec_env.cpp
  src/curriculum.cpp
  src/record.cpp
  src/mcap.cpp
  src/progress.cpp)
add_library(navsafe::common ALIAS navsafe_common)
target_include_directories(navsafe_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
find_package(ZLIB REQUIRED)  # CRC-32 of record entries
target_link_libraries(navsafe_common PUBLIC navsafe::base navsafe::proto box2d::box2d spdlog::spdlog
                      PRIVATE yaml-cpp ZLIB::ZLIB)
# The simulation core's own flags (also printed by --version).
set(NAVSAFE_SIM_CORE_FLAGS -ffp-contract=off -O3)
target_compile_options(navsafe_common PRIVATE ${NAVSAFE_WARNINGS} ${NAVSAFE_SIM_CORE_FLAGS})
set_target_properties(navsafe_common PROPERTIES POSITION_INDEPENDENT_CODE ON)

# navsafe::cli — the command line of every executable (CLI11) and the build's
# identity for --version: git describe (refreshed at every build, written
# only when it changes) and the configure-time compiler settings.
string(TOUPPER "${CMAKE_BUILD_TYPE}" _bt)
string(STRIP "${CMAKE_CXX_FLAGS} ${CMAKE_CXX_FLAGS_${_bt}} -march=${NAVSAFE_ARCH}"
       NAVSAFE_ALL_CXX_FLAGS)
list(JOIN NAVSAFE_SIM_CORE_FLAGS " " NAVSAFE_SIM_CORE_FLAGS_TEXT)
if(NAVSAFE_SANITIZE)
  set(NAVSAFE_SANITIZE_01 1)
else()
  set(NAVSAFE_SANITIZE_01 0)
endif()
set(NAVSAFE_VERSION_DIR ${CMAKE_CURRENT_BINARY_DIR}/version)
configure_file(src/build_info.h.in ${NAVSAFE_VERSION_DIR}/navsafe/common/build_info.h @ONLY)
add_custom_target(navsafe_git_describe
  COMMAND ${CMAKE_COMMAND} -DSRC=${PROJECT_SOURCE_DIR}
          -DOUT=${NAVSAFE_VERSION_DIR}/navsafe/common/git_describe.h
          -P ${PROJECT_SOURCE_DIR}/cmake/git_describe.cmake
  BYPRODUCTS ${NAVSAFE_VERSION_DIR}/navsafe/common/git_describe.h
  COMMENT "git describe"
  VERBATIM)
add_library(navsafe_cli STATIC src/cli_app.cpp src/version.cpp)
add_library(navsafe::cli ALIAS navsafe_cli)
add_dependencies(navsafe_cli navsafe_git_describe)
target_include_directories(navsafe_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                           PRIVATE ${NAVSAFE_VERSION_DIR})
target_link_libraries(navsafe_cli PUBLIC CLI11::CLI11 spdlog::spdlog)
target_compile_options(navsafe_cli PRIVATE ${NAVSAFE_WARNINGS})

add_executable(navsafe-sim tools/sim_cli.cpp)
target_link_libraries(navsafe-sim PRIVATE navsafe::common navsafe::cli)
target_compile_options(navsafe-sim PRIVATE ${NAVSAFE_WARNINGS})
