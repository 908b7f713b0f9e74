# navsafe-bench-dds: lockstep over DDS (navsafe-server + navsafe::client)
# beside in-process stepping and a bare Fast DDS ping-pong; see the file.
if(TARGET navsafe_client AND TARGET navsafe-server)
  add_executable(navsafe-bench-dds ${CMAKE_CURRENT_LIST_DIR}/dds_bench.cpp)
  target_link_libraries(navsafe-bench-dds PRIVATE navsafe::client navsafe::server navsafe::cli)
  target_compile_options(navsafe-bench-dds PRIVATE ${NAVSAFE_WARNINGS})
  target_compile_definitions(navsafe-bench-dds PRIVATE
    NAVSAFE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    NAVSAFE_SERVER_EXE="$<TARGET_FILE:navsafe-server>")
  add_dependencies(navsafe-bench-dds navsafe-server)
endif()
