# navsafe: the launcher (demo | train | eval | compare) that starts and
# supervises the service's processes.
add_executable(navsafe launcher/navsafe.cpp)
target_link_libraries(navsafe PRIVATE navsafe::server)
target_compile_options(navsafe PRIVATE ${NAVSAFE_WARNINGS})

# navsafe-bench-policy: Table I of a checkpoint, in process, judged by the
# evaluator's metrics (benchmark set, scenario files, class-shuffle ablation).
if(TARGET navsafe_agent AND TARGET navsafe_evaluator)
  add_executable(navsafe-bench-policy bench_policy.cpp)
  target_link_libraries(navsafe-bench-policy PRIVATE navsafe::agent navsafe::evaluator navsafe::cli)
  target_compile_options(navsafe-bench-policy PRIVATE ${NAVSAFE_WARNINGS})
endif()
