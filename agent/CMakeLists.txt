# navsafe::agent — the learner: policy network (Eigen, hand-written backward),
# PPO, the EnvBackend interface with its in-process implementation, the
# trainer, checkpoints, and the navsafe-agent CLI.

# agent.proto imports navsafe/config.proto (from common/); generated into the
# build tree like common's protos.
set(NAVSAFE_AGENT_PROTO_DIR ${CMAKE_CURRENT_SOURCE_DIR}/proto)
navsafe_protobuf_library(navsafe_agent_proto
  PROTO_DIR ${NAVSAFE_AGENT_PROTO_DIR}
  PROTOS ${NAVSAFE_AGENT_PROTO_DIR}/navsafe/agent.proto
  IMPORT_DIRS ${PROJECT_SOURCE_DIR}/common/proto
  DEPENDS ${PROJECT_SOURCE_DIR}/common/proto/navsafe/config.proto
  LINK navsafe::proto)

add_library(navsafe_agent STATIC
  src/agent_config.cpp
  src/params.cpp
  src/layers.cpp
  src/normalizer.cpp
  src/policy_net.cpp
  src/adam.cpp
  src/parallel.cpp
  src/ppo.cpp
  src/policy.cpp
  src/backend.cpp
  src/checkpoint.cpp
  src/trainer.cpp
  src/evaluate.cpp)
add_library(navsafe::agent ALIAS navsafe_agent)
target_include_directories(navsafe_agent PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(navsafe_agent PUBLIC navsafe::common navsafe_agent_proto Eigen3::Eigen
                      Threads::Threads PRIVATE nlohmann_json::nlohmann_json)
# -funroll-loops helps the small element-wise gate loops; no -ffast-math (the
# gradient checks and NaN detection need IEEE semantics).
target_compile_options(navsafe_agent PRIVATE ${NAVSAFE_WARNINGS} -O3 -funroll-loops)
set_target_properties(navsafe_agent PROPERTIES POSITION_INDEPENDENT_CODE ON)

add_executable(navsafe-agent tools/agent_main.cpp)
target_link_libraries(navsafe-agent PRIVATE navsafe::agent navsafe::cli)
target_compile_options(navsafe-agent PRIVATE ${NAVSAFE_WARNINGS})

# navsafe::agent_dds — the learner's DDS half: DdsBackend (EnvBackend over
# navsafe::client), `run` over DDS, and the learn/act split (loopback TCP,
# proto/navsafe/distributed.proto). agent/ is configured before server/, so
# `if(TARGET navsafe_client)` cannot see the client yet: the condition is
# the one under which server/ builds it (target names resolve at generate
# time).
if(NAVSAFE_BUILD_DDS AND EXISTS ${PROJECT_SOURCE_DIR}/client/CMakeLists.txt)
  navsafe_protobuf_library(navsafe_agent_dist_proto
    PROTO_DIR ${NAVSAFE_AGENT_PROTO_DIR}
    PROTOS ${NAVSAFE_AGENT_PROTO_DIR}/navsafe/distributed.proto
    IMPORT_DIRS ${PROJECT_SOURCE_DIR}/common/proto
    DEPENDS ${NAVSAFE_AGENT_PROTO_DIR}/navsafe/agent.proto
            ${PROJECT_SOURCE_DIR}/common/proto/navsafe/config.proto
    LINK navsafe_agent_proto)

  add_library(navsafe_agent_dds STATIC
    src/dds_backend.cpp
    src/dds_run.cpp
    src/dds_cli.cpp
    src/distributed_wire.cpp
    src/distributed_learner.cpp
    src/distributed_worker.cpp)
  add_library(navsafe::agent_dds ALIAS navsafe_agent_dds)
  target_include_directories(navsafe_agent_dds PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(navsafe_agent_dds PUBLIC navsafe::agent navsafe::cli navsafe::client
                        navsafe_agent_dist_proto spdlog::spdlog)
  target_compile_options(navsafe_agent_dds PRIVATE ${NAVSAFE_WARNINGS})

  target_link_libraries(navsafe-agent PRIVATE navsafe::agent_dds)
  target_compile_definitions(navsafe-agent PRIVATE NAVSAFE_AGENT_WITH_DDS)
endif()
