# navsafe-bench-eval: the evaluator pipeline (decode + metric update) fed
# from a recorded stream; items_per_second = world-state samples per second.
if(TARGET navsafe_evaluator)
  add_executable(navsafe-bench-eval ${CMAKE_CURRENT_LIST_DIR}/eval_bench.cpp)
  target_link_libraries(navsafe-bench-eval PRIVATE navsafe::evaluator benchmark::benchmark
                        benchmark::benchmark_main)
  target_compile_options(navsafe-bench-eval PRIVATE ${NAVSAFE_WARNINGS})
  target_compile_definitions(navsafe-bench-eval PRIVATE NAVSAFE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
