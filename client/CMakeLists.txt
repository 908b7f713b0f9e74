# navsafe::client — the server's peer over the wire: discover servers,
# attach to envs, step them in lockstep (batched or per env), send control. Used by the learner's DDS backend, the
# evaluator, the example planner, the tests and the benchmark.
add_library(navsafe_client STATIC src/client.cpp)
add_library(navsafe::client ALIAS navsafe_client)
target_include_directories(navsafe_client PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(navsafe_client PUBLIC navsafe::idl navsafe::common spdlog::spdlog
                      Threads::Threads)
target_compile_options(navsafe_client PRIVATE ${NAVSAFE_WARNINGS})
set_target_properties(navsafe_client PROPERTIES POSITION_INDEPENDENT_CODE ON)
