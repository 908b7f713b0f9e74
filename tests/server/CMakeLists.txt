# Tests of the DDS service. Unit tests (label `unit`) need no network.
# Integration tests (label `integration`) start real navsafe-server /
# planner processes on loopback; each test picks its own DDS domain and
# partition from its pid, bounds its time and kills what it started.
include(GoogleTest)

set(NAVSAFE_SERVER_TEST_DEFS
  NAVSAFE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  NAVSAFE_BINARY_DIR="${PROJECT_BINARY_DIR}"
  NAVSAFE_SERVER_EXE="$<TARGET_FILE:navsafe-server>"
  NAVSAFE_PLANNER_EXE="$<TARGET_FILE:navsafe-example-planner>")

function(navsafe_server_test name label timeout)
  add_executable(${name} ${CMAKE_CURRENT_SOURCE_DIR}/${name}.cpp)
  target_link_libraries(${name} PRIVATE navsafe::server navsafe::client GTest::gtest
                        GTest::gtest_main)
  target_compile_options(${name} PRIVATE ${NAVSAFE_WARNINGS})
  target_compile_definitions(${name} PRIVATE ${NAVSAFE_SERVER_TEST_DEFS})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  if(label STREQUAL "integration")
    add_dependencies(${name} navsafe-server navsafe-example-planner)
  endif()
  gtest_discover_tests(${name} PROPERTIES LABELS ${label} TIMEOUT ${timeout}
                       DISCOVERY_TIMEOUT 60)
endfunction()

navsafe_server_test(env_host_test unit 60)
navsafe_server_test(round_engine_test unit 60)
navsafe_server_test(server_config_test unit 60)
navsafe_server_test(shm_clean_test unit 60)
navsafe_server_test(shm_channel_test unit 60)
navsafe_server_test(wire_decode_test unit 60)
navsafe_server_test(lockstep_test integration 90)
navsafe_server_test(env_config_test integration 60)
navsafe_server_test(robustness_test integration 90)
navsafe_server_test(realtime_test integration 90)
if(NAVSAFE_BUILD_BENCH)  # the target is defined in bench/, after tests/
  navsafe_server_test(bench_dds_test integration 120)
  target_compile_definitions(bench_dds_test PRIVATE
                             NAVSAFE_BENCH_DDS_EXE="$<TARGET_FILE:navsafe-bench-dds>")
  add_dependencies(bench_dds_test navsafe-bench-dds)
endif()

# Issue 28's hostile-domain tests: a helper that joins with another
# participant's GUID prefix, and the tests that use it.
add_executable(navsafe_test_spoof_peer ${CMAKE_CURRENT_SOURCE_DIR}/spoof_peer_main.cpp)
target_link_libraries(navsafe_test_spoof_peer PRIVATE navsafe::idl)
target_compile_options(navsafe_test_spoof_peer PRIVATE ${NAVSAFE_WARNINGS})
navsafe_server_test(hardening_test integration 120)
target_compile_definitions(hardening_test PRIVATE
                           NAVSAFE_SPOOF_PEER_EXE="$<TARGET_FILE:navsafe_test_spoof_peer>")
add_dependencies(hardening_test navsafe_test_spoof_peer)
