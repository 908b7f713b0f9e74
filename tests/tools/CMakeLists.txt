# Recordings read back by other tools: MCAP files checked with the official
# reader (@mcap/core under node; tests/tools/mcap_reader).
find_program(NAVSAFE_NODE node)
if(TARGET navsafe_recording)
  set(_mcap ${CMAKE_CURRENT_SOURCE_DIR}/mcap_reader/run_check.sh)
  if(NOT NAVSAFE_NODE)
    message(WARNING "node not found: the mcap_reader_* tests will fail (run scripts/setup.sh)")
  endif()
  add_test(NAME mcap_reader_sim COMMAND bash ${_mcap} sim ${PROJECT_SOURCE_DIR}
                                        $<TARGET_FILE:navsafe-sim>)
  add_test(NAME mcap_reader_sim_record_format
           COMMAND bash ${_mcap} sim-format ${PROJECT_SOURCE_DIR} $<TARGET_FILE:navsafe-sim>)
  add_test(NAME mcap_sim_full_disk_is_an_error
           COMMAND bash ${_mcap} full-disk ${PROJECT_SOURCE_DIR} $<TARGET_FILE:navsafe-sim>)
  add_test(NAME mcap_killed_run_keeps_finished_episodes
           COMMAND bash ${_mcap} killed ${PROJECT_SOURCE_DIR} $<TARGET_FILE:navsafe-sim>)
  set(_tests mcap_reader_sim mcap_reader_sim_record_format mcap_sim_full_disk_is_an_error
             mcap_killed_run_keeps_finished_episodes)
  if(TARGET navsafe-bench-policy)
    add_test(NAME mcap_reader_bench_policy
             COMMAND bash ${_mcap} bench-policy ${PROJECT_SOURCE_DIR}
                     $<TARGET_FILE:navsafe-bench-policy>)
    add_test(NAME mcap_bench_policy_full_disk_is_an_error
             COMMAND bash ${_mcap} full-disk-bench ${PROJECT_SOURCE_DIR}
                     $<TARGET_FILE:navsafe-bench-policy>)
    list(APPEND _tests mcap_reader_bench_policy mcap_bench_policy_full_disk_is_an_error)
  endif()
  if(TARGET navsafe-example-cpp)
    add_test(NAME use_it_from_cpp_example
             COMMAND bash ${_mcap} example-cpp ${PROJECT_SOURCE_DIR}
                     $<TARGET_FILE:navsafe-example-cpp>)
    list(APPEND _tests use_it_from_cpp_example)
  endif()
  set_tests_properties(${_tests} PROPERTIES LABELS integration TIMEOUT 300)
endif()
