# navsafe::server — navsafe-server: K envs of navsafe::common behind the DDS
# topics of docs/protocol.md (lockstep and real-time). navsafe::client — the
# client library (server/client/). navsafe-example-planner — an external
# planner driving a robot through the topics alone.

# server.proto (ServerConfig) generated into the build tree.
set(NAVSAFE_SERVER_PROTO_DIR ${CMAKE_CURRENT_SOURCE_DIR}/proto)
set(NAVSAFE_SERVER_PROTO_OUT ${CMAKE_CURRENT_BINARY_DIR}/gen)
file(MAKE_DIRECTORY ${NAVSAFE_SERVER_PROTO_OUT}/navsafe)
add_custom_command(
  OUTPUT ${NAVSAFE_SERVER_PROTO_OUT}/navsafe/server.pb.cc ${NAVSAFE_SERVER_PROTO_OUT}/navsafe/server.pb.h
  COMMAND protobuf::protoc --cpp_out=${NAVSAFE_SERVER_PROTO_OUT} -I${NAVSAFE_SERVER_PROTO_DIR}
          ${NAVSAFE_SERVER_PROTO_DIR}/navsafe/server.proto
  DEPENDS ${NAVSAFE_SERVER_PROTO_DIR}/navsafe/server.proto protobuf::protoc
  COMMENT "protoc server.proto")
add_library(navsafe_server_proto STATIC ${NAVSAFE_SERVER_PROTO_OUT}/navsafe/server.pb.cc)
target_include_directories(navsafe_server_proto PUBLIC ${NAVSAFE_SERVER_PROTO_OUT})
target_link_libraries(navsafe_server_proto PUBLIC protobuf::libprotobuf)
set_target_properties(navsafe_server_proto PROPERTIES POSITION_INDEPENDENT_CODE ON)

add_library(navsafe_server STATIC
  src/env_host.cpp
  src/round_engine.cpp
  src/step_pool.cpp
  src/server_config.cpp
  src/sim_server.cpp
  src/child_process.cpp)
add_library(navsafe::server ALIAS navsafe_server)
target_include_directories(navsafe_server PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(navsafe_server PUBLIC navsafe::idl navsafe::common navsafe_server_proto
                      spdlog::spdlog Threads::Threads)
target_compile_options(navsafe_server PRIVATE ${NAVSAFE_WARNINGS})

add_executable(navsafe-server tools/server_main.cpp)
target_link_libraries(navsafe-server PRIVATE navsafe::server navsafe::cli)
target_compile_options(navsafe-server PRIVATE ${NAVSAFE_WARNINGS})

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/client/CMakeLists.txt)
  add_subdirectory(client)
  add_executable(navsafe-example-planner planner/example_planner.cpp)
  target_link_libraries(navsafe-example-planner PRIVATE navsafe::client navsafe::cli)
  target_compile_options(navsafe-example-planner PRIVATE ${NAVSAFE_WARNINGS})
endif()
