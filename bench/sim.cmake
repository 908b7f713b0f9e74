add_executable(navsafe-bench-sim ${CMAKE_CURRENT_LIST_DIR}/sim_bench.cpp)
target_link_libraries(navsafe-bench-sim PRIVATE navsafe::common benchmark::benchmark)
target_compile_options(navsafe-bench-sim PRIVATE ${NAVSAFE_WARNINGS})
target_compile_definitions(navsafe-bench-sim PRIVATE NAVSAFE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
