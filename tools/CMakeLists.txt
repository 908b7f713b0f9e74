# navsafe: the launcher (demo | train | eval | compare) that starts and
# supervises the service's processes.
add_executable(navsafe launcher/navsafe.cpp)
target_link_libraries(navsafe PRIVATE navsafe::server)
target_compile_options(navsafe PRIVATE ${NAVSAFE_WARNINGS})
