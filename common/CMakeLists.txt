# navsafe::common — the simulation core (no DDS, no threads of its own).

# Generated protobuf code lives in the build tree.
set(NAVSAFE_PROTO_DIR ${CMAKE_CURRENT_SOURCE_DIR}/proto)
set(NAVSAFE_PROTOS
  ${NAVSAFE_PROTO_DIR}/navsafe/config.proto
  ${NAVSAFE_PROTO_DIR}/navsafe/scenario.proto
  ${NAVSAFE_PROTO_DIR}/navsafe/record.proto)
set(PROTO_OUT ${CMAKE_CURRENT_BINARY_DIR}/gen)
file(MAKE_DIRECTORY ${PROTO_OUT}/navsafe)
set(PROTO_SRCS "")
foreach(p ${NAVSAFE_PROTOS})
  get_filename_component(n ${p} NAME_WE)
  list(APPEND PROTO_SRCS ${PROTO_OUT}/navsafe/${n}.pb.cc)
  add_custom_command(
    OUTPUT ${PROTO_OUT}/navsafe/${n}.pb.cc ${PROTO_OUT}/navsafe/${n}.pb.h
    COMMAND protobuf::protoc --cpp_out=${PROTO_OUT} -I${NAVSAFE_PROTO_DIR} ${p}
    DEPENDS ${p} protobuf::protoc
    COMMENT "protoc ${n}.proto")
endforeach()

add_library(navsafe_proto STATIC ${PROTO_SRCS})
add_library(navsafe::proto ALIAS navsafe_proto)
target_include_directories(navsafe_proto PUBLIC ${PROTO_OUT})
target_link_libraries(navsafe_proto PUBLIC protobuf::libprotobuf)
set_target_properties(navsafe_proto PROPERTIES POSITION_INDEPENDENT_CODE ON)

add_library(navsafe_common STATIC
  src/status.cpp
  src/file_io.cpp
  src/rng.cpp
  src/model.cpp
  src/static_world.cpp
  src/guidance.cpp
  src/map_loader.cpp
  src/lidar.cpp
  src/pedestrians.cpp
  src/zones.cpp
  src/rewards.cpp
  src/observation.cpp
  src/scenario.cpp
  src/env.cpp
  src/vec_env.cpp
  src/curriculum.cpp
  src/record.cpp)
add_library(navsafe::common ALIAS navsafe_common)
target_include_directories(navsafe_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
find_package(ZLIB REQUIRED)  # CRC-32 of record entries
target_link_libraries(navsafe_common PUBLIC navsafe::proto box2d::box2d spdlog::spdlog)
target_link_libraries(navsafe_common PRIVATE ZLIB::ZLIB)
target_compile_options(navsafe_common PRIVATE ${NAVSAFE_WARNINGS} -ffp-contract=off -O3)
set_target_properties(navsafe_common PROPERTIES POSITION_INDEPENDENT_CODE ON)

add_executable(navsafe-sim tools/sim_cli.cpp)
target_link_libraries(navsafe-sim PRIVATE navsafe::common)
target_compile_options(navsafe-sim PRIVATE ${NAVSAFE_WARNINGS})
