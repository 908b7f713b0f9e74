# Benchmarks (Google Benchmark or bench executables printing a table). Run by
# hand, never in CI. Each module adds its own fragment: bench/<module>.cmake.
file(GLOB NAVSAFE_BENCH_FRAGMENTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cmake)
foreach(f ${NAVSAFE_BENCH_FRAGMENTS})
  include(${f})
endforeach()
