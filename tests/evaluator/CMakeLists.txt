# Evaluator tests: one executable per *_test.cpp. Files named *_it_test.cpp
# start processes (Prometheus, Chromium) and are labelled integration.
file(GLOB NAVSAFE_EVAL_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
foreach(src ${NAVSAFE_EVAL_TESTS})
  get_filename_component(name ${src} NAME_WE)
  # dds_*: need the DDS adapter and the server / planner programs.
  if(name MATCHES "^dds_" AND NOT TARGET navsafe_evaluator_dds)
    continue()
  endif()
  # bench_policy_*: runs the navsafe-bench-policy tool (built with the agent);
  # launcher_*: the navsafe launcher and every program it starts.
  if(name MATCHES "^(bench_policy|launcher)" AND NOT TARGET navsafe-bench-policy)
    continue()
  endif()
  if(name MATCHES "^launcher" AND NOT TARGET navsafe-agent)
    continue()
  endif()
  set(tname eval_${name})
  add_executable(${tname} ${src})
  target_link_libraries(${tname} PRIVATE navsafe::evaluator PkgConfig::NAVSAFE_HTTPLIB GTest::gtest
                        GTest::gtest_main)
  target_compile_options(${tname} PRIVATE ${NAVSAFE_WARNINGS})
  target_compile_definitions(${tname} PRIVATE
    NAVSAFE_SOURCE_DIR="${PROJECT_SOURCE_DIR}" NAVSAFE_BINARY_DIR="${PROJECT_BINARY_DIR}")
  if(name MATCHES "^dds_")
    target_link_libraries(${tname} PRIVATE navsafe::evaluator_dds navsafe::server)
    add_dependencies(${tname} navsafe-eval navsafe-server navsafe-example-planner)
  endif()
  if(name MATCHES "^bench_policy")
    add_dependencies(${tname} navsafe-bench-policy)
  endif()
  if(name MATCHES "^launcher")
    add_dependencies(${tname} navsafe navsafe-bench-policy navsafe-server navsafe-agent
                     navsafe-eval navsafe-sim navsafe-example-planner navsafe-ros2-bridge)
  endif()
  # launcher_live_page: decodes Chromium's screenshots (PNG) with zlib.
  if(name STREQUAL "launcher_live_page_it_test")
    find_package(ZLIB REQUIRED)
    target_link_libraries(${tname} PRIVATE ZLIB::ZLIB)
  endif()
  if(name MATCHES "_it_test$")
    gtest_discover_tests(${tname} PROPERTIES LABELS integration TIMEOUT 120
                         DISCOVERY_TIMEOUT 60)
  else()
    gtest_discover_tests(${tname} PROPERTIES LABELS unit TIMEOUT 60 DISCOVERY_TIMEOUT 60)
  endif()
endforeach()
