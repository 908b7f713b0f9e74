# navsafe-bench-sim: BM_EnvStep/<humans>, BM_LidarScan/<method>, ...
file(GLOB NAVSAFE_SIM_BENCH_SRCS CONFIGURE_DEPENDS ${CMAKE_CURRENT_LIST_DIR}/sim_*.cpp)
add_executable(navsafe-bench-sim ${NAVSAFE_SIM_BENCH_SRCS})
target_link_libraries(navsafe-bench-sim PRIVATE navsafe::common benchmark::benchmark
                      benchmark::benchmark_main)
target_compile_options(navsafe-bench-sim PRIVATE ${NAVSAFE_WARNINGS})
target_compile_definitions(navsafe-bench-sim PRIVATE NAVSAFE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
