# Tests of the learner's DDS half (agent/: navsafe::agent_dds). Unit tests
# (label `unit`) need no network. Integration tests (label `integration`)
# start real navsafe-server and navsafe-agent processes on loopback; each
# test picks its own DDS domain and partition from its pid, bounds its time
# and kills what it started (tests/server/test_support.h).
include(GoogleTest)

set(NAVSAFE_AGENT_DDS_TEST_DEFS
  NAVSAFE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  NAVSAFE_BINARY_DIR="${PROJECT_BINARY_DIR}"
  NAVSAFE_SERVER_EXE="$<TARGET_FILE:navsafe-server>"
  NAVSAFE_AGENT_EXE="$<TARGET_FILE:navsafe-agent>")

function(navsafe_agent_dds_test name label timeout)
  add_executable(${name} ${CMAKE_CURRENT_SOURCE_DIR}/${name}.cpp)
  target_link_libraries(${name} PRIVATE navsafe::agent_dds navsafe::server GTest::gtest
                        GTest::gtest_main)
  target_compile_options(${name} PRIVATE ${NAVSAFE_WARNINGS})
  target_compile_definitions(${name} PRIVATE ${NAVSAFE_AGENT_DDS_TEST_DEFS})
  # test_support.h of the server tests; the agent's private wire header.
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}
                             ${PROJECT_SOURCE_DIR}/tests/server ${PROJECT_SOURCE_DIR}/agent/src)
  if(label STREQUAL "integration")
    add_dependencies(${name} navsafe-server navsafe-agent)
  endif()
  gtest_discover_tests(${name} PROPERTIES LABELS ${label} TIMEOUT ${timeout}
                       DISCOVERY_TIMEOUT 60)
endfunction()

navsafe_agent_dds_test(distributed_test unit 60)
navsafe_agent_dds_test(dds_backend_it_test integration 180)
navsafe_agent_dds_test(distributed_it_test integration 180)
# DDS Security: certificates made by the launcher's `navsafe security init`.
navsafe_agent_dds_test(secure_train_it_test integration 240)
target_compile_definitions(secure_train_it_test PRIVATE NAVSAFE_LAUNCHER_EXE="$<TARGET_FILE:navsafe>")
add_dependencies(secure_train_it_test navsafe)
