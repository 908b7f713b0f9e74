# navsafe_protobuf_library(<target>
#     PROTO_DIR <dir>             # the -I root the .proto paths are relative to
#     PROTOS <file>...            # .proto files under PROTO_DIR (absolute paths)
#     [IMPORT_DIRS <dir>...]      # further -I roots (imported protos)
#     [DEPENDS <file>...]         # imported .proto files (rebuild when they change)
#     [LINK <target>...])         # PUBLIC link: the libraries of imported protos
#
# The one protoc rule of the build: generates <name>.pb.cc/.pb.h of each
# proto into ${CMAKE_CURRENT_BINARY_DIR}/gen/navsafe/ and builds them as the
# static, position-independent library <target>, whose PUBLIC include
# directory is that gen/ folder and which links protobuf::libprotobuf.
function(navsafe_protobuf_library target)
  cmake_parse_arguments(ARG "" "PROTO_DIR" "PROTOS;IMPORT_DIRS;DEPENDS;LINK" ${ARGN})
  if(NOT ARG_PROTO_DIR OR NOT ARG_PROTOS)
    message(FATAL_ERROR "navsafe_protobuf_library(${target}): PROTO_DIR and PROTOS are required")
  endif()
  set(out ${CMAKE_CURRENT_BINARY_DIR}/gen)
  file(MAKE_DIRECTORY ${out}/navsafe)
  set(includes -I${ARG_PROTO_DIR})
  foreach(d ${ARG_IMPORT_DIRS})
    list(APPEND includes -I${d})
  endforeach()
  set(srcs "")
  foreach(p ${ARG_PROTOS})
    get_filename_component(n ${p} NAME_WE)
    list(APPEND srcs ${out}/navsafe/${n}.pb.cc)
    add_custom_command(
      OUTPUT ${out}/navsafe/${n}.pb.cc ${out}/navsafe/${n}.pb.h
      COMMAND protobuf::protoc --cpp_out=${out} ${includes} ${p}
      DEPENDS ${p} ${ARG_DEPENDS} protobuf::protoc
      COMMENT "protoc ${n}.proto")
  endforeach()
  add_library(${target} STATIC ${srcs})
  target_include_directories(${target} PUBLIC ${out})
  target_link_libraries(${target} PUBLIC protobuf::libprotobuf ${ARG_LINK})
  set_target_properties(${target} PROPERTIES POSITION_INDEPENDENT_CODE ON)
endfunction()
