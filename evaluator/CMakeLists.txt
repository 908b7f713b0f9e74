# navsafe::evaluator — metrics from ground truth (SPEC §8), outputs, report,
# live monitoring. The core library has no DDS; the DDS adapter is a separate
# target built only when the client library exists.
# Debian's cpp-httplib is a compiled library built with OpenSSL, zlib and
# brotli support: its pkg-config file carries the matching defines (the class
# layout depends on them), so use it rather than the bare header.
find_package(PkgConfig REQUIRED)
pkg_check_modules(NAVSAFE_HTTPLIB REQUIRED IMPORTED_TARGET GLOBAL cpp-httplib)

# navsafe::recording — episode recorders by format: .navrec (common/) and
# MCAP with ROS 2 messages serialised by the generated types of
# idl/ros2/ros2_msgs.idl (fastcdr; no DDS entity is created).
add_library(navsafe_recording STATIC src/ros2_schemas.cpp src/mcap_recorder.cpp src/recorder.cpp)
add_library(navsafe::recording ALIAS navsafe_recording)
target_include_directories(navsafe_recording PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(navsafe_recording PUBLIC navsafe::common
                      PRIVATE navsafe::ros2_idl navsafe::cli nlohmann_json::nlohmann_json)
target_compile_options(navsafe_recording PRIVATE ${NAVSAFE_WARNINGS})
set_target_properties(navsafe_recording PROPERTIES POSITION_INDEPENDENT_CODE ON)
# navsafe-sim (common/tools) records MCAP through it.
target_link_libraries(navsafe-sim PRIVATE navsafe::recording)
target_compile_definitions(navsafe-sim PRIVATE NAVSAFE_SIM_WITH_MCAP=1)

add_library(navsafe_evaluator STATIC
  src/episode.cpp
  src/stats.cpp
  src/aggregate.cpp
  src/shuffle_ceiling.cpp
  src/json.cpp
  src/results_io.cpp
  src/record_replay.cpp
  src/env_adapter.cpp
  src/report.cpp
  src/monitor.cpp
  src/live_page.cpp
  src/evaluator.cpp
  src/bench_run.cpp)
add_library(navsafe::evaluator ALIAS navsafe_evaluator)
target_include_directories(navsafe_evaluator PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(navsafe_evaluator PUBLIC navsafe::common navsafe::proto navsafe::recording
                      Threads::Threads
                      PRIVATE PkgConfig::NAVSAFE_HTTPLIB nlohmann_json::nlohmann_json)
target_compile_options(navsafe_evaluator PRIVATE ${NAVSAFE_WARNINGS})
# Linked into the Python module (python/) too.
set_target_properties(navsafe_evaluator PROPERTIES POSITION_INDEPENDENT_CODE ON)

add_executable(navsafe-eval tools/eval_main.cpp)
target_link_libraries(navsafe-eval PRIVATE navsafe::evaluator navsafe::cli)
target_compile_options(navsafe-eval PRIVATE ${NAVSAFE_WARNINGS})

# The DDS adapter and the live / benchmark subcommands: only with the DDS
# client library (navsafe::idl, navsafe::client for --schedule and the env
# config, navsafe::base's ChildProcess).
if(TARGET navsafe_client AND TARGET navsafe_server)
  add_library(navsafe_evaluator_dds STATIC src/dds_source.cpp src/dds_cli.cpp)
  add_library(navsafe::evaluator_dds ALIAS navsafe_evaluator_dds)
  target_link_libraries(navsafe_evaluator_dds PUBLIC navsafe::evaluator navsafe::cli navsafe::idl
                        PRIVATE navsafe::client navsafe::base spdlog::spdlog)
  target_compile_options(navsafe_evaluator_dds PRIVATE ${NAVSAFE_WARNINGS})
  target_link_libraries(navsafe-eval PRIVATE navsafe::evaluator_dds)
  target_compile_definitions(navsafe-eval PRIVATE NAVSAFE_EVAL_WITH_DDS=1)
endif()
