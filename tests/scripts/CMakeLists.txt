# The repository's scripts, run for real on a scratch copy of the repository
# (scripts/, configs/, a few shipped policies): training never overwrites a
# shipped policy, --ship says what it replaced, and the evaluation scripts
# refuse to overwrite shipped results without --ship.
if(TARGET navsafe-agent)
  add_test(NAME scripts_never_overwrite_shipped_files
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/ship_test.sh ${PROJECT_SOURCE_DIR}
                   $<TARGET_FILE:navsafe-agent>)
  set_tests_properties(scripts_never_overwrite_shipped_files PROPERTIES LABELS integration
                       TIMEOUT 300)
endif()
if(TARGET navsafe-agent AND TARGET navsafe-bench-policy AND TARGET navsafe-eval)
  add_test(NAME scripts_generalist_chain_and_suite_report
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/generalist_scripts_test.sh ${PROJECT_SOURCE_DIR}
                   $<TARGET_FILE:navsafe-agent> $<TARGET_FILE:navsafe-bench-policy>
                   $<TARGET_FILE:navsafe-eval>)
  set_tests_properties(scripts_generalist_chain_and_suite_report PROPERTIES LABELS integration
                       TIMEOUT 600)
endif()
