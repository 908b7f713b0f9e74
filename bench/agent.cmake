# navsafe-bench-agent: BM_PolicyInference/<B>, BM_Forward/<B>, BM_PpoUpdate/<B>.
if(TARGET navsafe_agent)
  add_executable(navsafe-bench-agent ${CMAKE_CURRENT_LIST_DIR}/agent_bench.cpp)
  target_link_libraries(navsafe-bench-agent PRIVATE navsafe::agent benchmark::benchmark
                        benchmark::benchmark_main)
  target_compile_options(navsafe-bench-agent PRIVATE ${NAVSAFE_WARNINGS} -O3)
endif()
