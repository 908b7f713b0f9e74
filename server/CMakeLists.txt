# navsafe::server — navsafe-server: K envs of navsafe::common behind the DDS
# topics of docs/protocol.md (lockstep and real-time): the round engine and
# its DDS adapter. navsafe-example-planner — an external planner driving a
# robot through the topics alone (with the client library, client/).
# navsafe-ros2-bridge — a real-time server's robots as ROS 2 topics
# (server/ros2/).

# server.proto (ServerConfig) generated into the build tree.
navsafe_protobuf_library(navsafe_server_proto
  PROTO_DIR ${CMAKE_CURRENT_SOURCE_DIR}/proto
  PROTOS ${CMAKE_CURRENT_SOURCE_DIR}/proto/navsafe/server.proto)

add_library(navsafe_server STATIC
  src/env_host.cpp
  src/round_engine.cpp
  src/step_pool.cpp
  src/server_config.cpp
  src/sim_server.cpp)
add_library(navsafe::server ALIAS navsafe_server)
target_include_directories(navsafe_server PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(navsafe_server PUBLIC navsafe::idl navsafe::common navsafe_server_proto
                      spdlog::spdlog Threads::Threads)
target_compile_options(navsafe_server PRIVATE ${NAVSAFE_WARNINGS})

add_executable(navsafe-server tools/server_main.cpp)
target_link_libraries(navsafe-server PRIVATE navsafe::server navsafe::cli)
target_compile_options(navsafe-server PRIVATE ${NAVSAFE_WARNINGS})

if(TARGET navsafe_client)
  add_executable(navsafe-example-planner planner/example_planner.cpp)
  target_link_libraries(navsafe-example-planner PRIVATE navsafe::client navsafe::cli)
  target_compile_options(navsafe-example-planner PRIVATE ${NAVSAFE_WARNINGS})
  add_subdirectory(ros2)
endif()
