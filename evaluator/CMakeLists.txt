# navsafe::evaluator — metrics from ground truth (SPEC §8), outputs, report,
# live monitoring. The core library has no DDS; the DDS adapter is a separate
# target built only when the client library exists.
find_path(NAVSAFE_HTTPLIB_INCLUDE httplib.h REQUIRED)

add_library(navsafe_evaluator STATIC
  src/episode.cpp
  src/stats.cpp
  src/aggregate.cpp
  src/json.cpp
  src/results_io.cpp
  src/record_replay.cpp
  src/env_adapter.cpp
  src/report.cpp)
add_library(navsafe::evaluator ALIAS navsafe_evaluator)
target_include_directories(navsafe_evaluator PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(navsafe_evaluator PUBLIC navsafe::common navsafe::proto Threads::Threads)
target_compile_options(navsafe_evaluator PRIVATE ${NAVSAFE_WARNINGS})
