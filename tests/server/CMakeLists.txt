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
navsafe_server_test(security_test unit 60)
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

# The ROS 2 message types on the wire (idl/ros2/).
navsafe_server_test(ros2_wire_test unit 60)
target_link_libraries(ros2_wire_test PRIVATE navsafe::ros2_idl)
navsafe_server_test(ros2_convert_test unit 60)
target_link_libraries(ros2_convert_test PRIVATE navsafe::ros2)
# The bridge end to end (server + bridge + a Fast DDS peer; a Cyclone DDS
# client where examples/cyclone is built).
navsafe_server_test(ros2_bridge_it_test integration 150)
target_link_libraries(ros2_bridge_it_test PRIVATE navsafe::ros2_idl)
target_compile_definitions(ros2_bridge_it_test PRIVATE
                           NAVSAFE_ROS2_BRIDGE_EXE="$<TARGET_FILE:navsafe-ros2-bridge>")
add_dependencies(ros2_bridge_it_test navsafe-ros2-bridge)
if(TARGET navsafe-cyclone-ros2-drive)
  target_compile_definitions(ros2_bridge_it_test PRIVATE
                             NAVSAFE_CYCLONE_DRIVE_EXE="$<TARGET_FILE:navsafe-cyclone-ros2-drive>")
  add_dependencies(ros2_bridge_it_test navsafe-cyclone-ros2-drive)
endif()
navsafe_server_test(cyclone_it_test integration 120)
if(TARGET navsafe-cyclone-drive)
  target_compile_definitions(cyclone_it_test PRIVATE
                             NAVSAFE_CYCLONE_NAVSAFE_DRIVE_EXE="$<TARGET_FILE:navsafe-cyclone-drive>")
  add_dependencies(cyclone_it_test navsafe-cyclone-drive)
endif()
# DDS Security: certificates made by the launcher's `navsafe security init`.
navsafe_server_test(security_it_test integration 120)
target_compile_definitions(security_it_test PRIVATE NAVSAFE_LAUNCHER_EXE="$<TARGET_FILE:navsafe>")
add_dependencies(security_it_test navsafe)
# The soak (scripts/soak.sh): its DDS helper (a heartbeat watcher and a
# foreign participant's control flood), and a short run of it as a test:
# 150 s, judged after 80 s of warm-up. The documented run is 30 minutes
# (docs/deployment.md). Not in the sanitizer builds: ASan's quarantine and
# TSan's shadow memory grow RSS by design, so flatness means nothing there.
add_executable(navsafe_test_soak_peer ${CMAKE_CURRENT_SOURCE_DIR}/soak_peer_main.cpp)
target_link_libraries(navsafe_test_soak_peer PRIVATE navsafe::server navsafe::client GTest::gtest)
target_compile_options(navsafe_test_soak_peer PRIVATE ${NAVSAFE_WARNINGS})
target_compile_definitions(navsafe_test_soak_peer PRIVATE ${NAVSAFE_SERVER_TEST_DEFS})
target_include_directories(navsafe_test_soak_peer PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
if(TARGET navsafe-eval AND NOT NAVSAFE_SANITIZE AND NOT NAVSAFE_TSAN)
  # 150 s, judged after 80 s: on an idle machine the lockstep server fills
  # its reply table, DDS histories and allocator arenas for about 70 s
  # (26 -> 83 MB, then flat within 1 % to 240 s; 2026-12-22), and a 30 s
  # warm-up judged that fill as growth. Its tolerance is 10 % (the 30-minute
  # run's is 5 %): on a clean CI clone the tail of the fill still read
  # +5.3 % after 80 s. A short run catches fast growth only; slow leaks are
  # the 30-minute run's to find (docs/testing.md).
  add_test(NAME soak_short
           COMMAND env NAVSAFE_BUILD_DIR=${PROJECT_BINARY_DIR} NAVSAFE_SOAK_WARMUP=80
                   NAVSAFE_SOAK_TOLERANCE=0.10
                   NAVSAFE_SOAK_PERIOD=3 NAVSAFE_SOAK_OUT=${CMAKE_CURRENT_BINARY_DIR}/soak_short
                   bash ${PROJECT_SOURCE_DIR}/scripts/soak.sh 150)
  set_tests_properties(soak_short PROPERTIES LABELS "integration;soak" TIMEOUT 300)
  add_dependencies(navsafe_test_soak_peer navsafe-server navsafe-example-planner navsafe-eval)
endif()
