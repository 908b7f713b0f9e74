# navsafe: the launcher (demo | train | eval | compare) that starts and
# supervises the service's processes.
# Its command line is CLI11's (Debian libcli11-dev, header-only); its
# --version names the source (git describe at configure time), the build
# type and the ISA level.
find_package(CLI11 REQUIRED)
execute_process(COMMAND git describe --always --dirty --tags
                WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
                OUTPUT_VARIABLE NAVSAFE_GIT_DESCRIBE OUTPUT_STRIP_TRAILING_WHITESPACE
                ERROR_QUIET RESULT_VARIABLE _navsafe_git_rc)
if(NOT _navsafe_git_rc EQUAL 0 OR NAVSAFE_GIT_DESCRIBE STREQUAL "")
  set(NAVSAFE_GIT_DESCRIBE "unknown")  # a source tree without git
endif()
configure_file(launcher/navsafe_launcher_version.h.in
               ${CMAKE_CURRENT_BINARY_DIR}/gen/navsafe_launcher_version.h @ONLY)
add_executable(navsafe launcher/navsafe.cpp)
target_include_directories(navsafe PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/gen)
target_link_libraries(navsafe PRIVATE navsafe::base navsafe::idl CLI11::CLI11)
target_compile_options(navsafe PRIVATE ${NAVSAFE_WARNINGS})

# navsafe-bench-policy: Table I of a checkpoint, in process, judged by the
# evaluator's metrics (benchmark set, scenario files, class-shuffle ablation).
if(TARGET navsafe_agent AND TARGET navsafe_evaluator)
  add_executable(navsafe-bench-policy bench_policy.cpp)
  target_link_libraries(navsafe-bench-policy PRIVATE navsafe::agent navsafe::evaluator navsafe::cli)
  target_compile_options(navsafe-bench-policy PRIVATE ${NAVSAFE_WARNINGS})
endif()
