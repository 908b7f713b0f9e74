# navsafe-example-cpp: navsafe's C++ API in process (docs/use-it-from.md):
# a shipped policy drives one benchmark episode, recorded as MCAP.
add_executable(navsafe-example-cpp use_it_from.cpp)
target_link_libraries(navsafe-example-cpp PRIVATE navsafe::agent navsafe::recording)
target_compile_options(navsafe-example-cpp PRIVATE ${NAVSAFE_WARNINGS})
