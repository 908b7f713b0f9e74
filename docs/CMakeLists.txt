# docs/configuration.md is generated from the comments of the .proto files:
#   cmake --build <build dir> --target docs-config
# rewrites it in the source tree, and the test docs_configuration_fresh fails
# when the committed page differs from what the protos say.
#
# Every config proto of the source tree is documented whatever the build
# options (the page must not depend on them). record.proto is a file format,
# not a config, and is left out.

if(TARGET navsafe-config-doc)
  return()  # added twice (tests/docker and a top-level add_subdirectory)
endif()

add_executable(navsafe-config-doc tools/config_doc.cpp)
target_link_libraries(navsafe-config-doc PRIVATE protobuf::libprotobuf navsafe::cli)
target_compile_options(navsafe-config-doc PRIVATE ${NAVSAFE_WARNINGS})

# Order of the page: the env config first, then scenario, server, learner,
# then any other config proto found (sorted), so a new module's proto shows
# up without editing this file.
set(_doc_first
  common/proto/navsafe/config.proto
  common/proto/navsafe/scenario.proto
  server/proto/navsafe/server.proto
  agent/proto/navsafe/agent.proto)
set(_doc_skip common/proto/navsafe/record.proto)
set(_doc_modules common idl server agent evaluator)

set(_doc_found "")
set(_doc_includes "")
foreach(m ${_doc_modules})
  if(IS_DIRECTORY ${PROJECT_SOURCE_DIR}/${m}/proto)
    list(APPEND _doc_includes -I${PROJECT_SOURCE_DIR}/${m}/proto)
    file(GLOB _g CONFIGURE_DEPENDS RELATIVE ${PROJECT_SOURCE_DIR}
         ${PROJECT_SOURCE_DIR}/${m}/proto/navsafe/*.proto)
    list(APPEND _doc_found ${_g})
  endif()
endforeach()
list(SORT _doc_found)

set(_doc_files "")
foreach(f ${_doc_first})
  if(EXISTS ${PROJECT_SOURCE_DIR}/${f})
    list(APPEND _doc_files ${f})
  endif()
endforeach()
foreach(f ${_doc_found})
  list(FIND _doc_files ${f} _i)
  list(FIND _doc_skip ${f} _s)
  if(_i EQUAL -1 AND _s EQUAL -1)
    list(APPEND _doc_files ${f})
  endif()
endforeach()

# protoc arguments (absolute paths) and the tool's VIRTUAL=LABEL pairs; the
# import path is what follows "<module>/proto/".
set(_doc_abs "")
set(_doc_pairs "")
foreach(f ${_doc_files})
  list(APPEND _doc_abs ${PROJECT_SOURCE_DIR}/${f})
  string(REGEX REPLACE "^[^/]+/proto/" "" _virt ${f})
  list(APPEND _doc_pairs "${_virt}=${f}")
endforeach()
# Imports outside the documented set (record.proto is never imported by a
# config, but keep protoc able to resolve any import).

set(NAVSAFE_CONFIG_DESC ${CMAKE_CURRENT_BINARY_DIR}/navsafe_config.desc)
add_custom_command(
  OUTPUT ${NAVSAFE_CONFIG_DESC}
  COMMAND protobuf::protoc --include_source_info --include_imports
          --descriptor_set_out=${NAVSAFE_CONFIG_DESC} ${_doc_includes} ${_doc_abs}
  DEPENDS ${_doc_abs} protobuf::protoc
  COMMENT "protoc --descriptor_set_out navsafe_config.desc (with comments)")
add_custom_target(navsafe_config_desc ALL DEPENDS ${NAVSAFE_CONFIG_DESC})
set(NAVSAFE_CONFIG_DESC ${NAVSAFE_CONFIG_DESC} PARENT_SCOPE)

add_custom_target(docs-config
  COMMAND navsafe-config-doc --descriptor-set ${NAVSAFE_CONFIG_DESC}
          --out ${PROJECT_SOURCE_DIR}/docs/configuration.md ${_doc_pairs}
  DEPENDS navsafe-config-doc ${NAVSAFE_CONFIG_DESC}
  COMMENT "Writing docs/configuration.md from the .proto comments"
  VERBATIM)

if(NAVSAFE_BUILD_TESTS)
  add_test(NAME docs_configuration_fresh
           COMMAND navsafe-config-doc --descriptor-set ${NAVSAFE_CONFIG_DESC}
                   --check ${PROJECT_SOURCE_DIR}/docs/configuration.md ${_doc_pairs})
  set_tests_properties(docs_configuration_fresh PROPERTIES LABELS unit TIMEOUT 60)
  # Every relative link of the README and the docs points at a file and an
  # anchor that exist.
  add_test(NAME docs_links_resolve
           COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/docs/tools/check_links.py
                   ${PROJECT_SOURCE_DIR})
  set_tests_properties(docs_links_resolve PROPERTIES LABELS unit TIMEOUT 60)
  # The code docs/use-it-from.md quotes is the examples' files, which tests
  # run (docs/tools/check_quotes.py --fix rewrites the quotes).
  add_test(NAME docs_quotes_match
           COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/docs/tools/check_quotes.py
                   ${PROJECT_SOURCE_DIR} docs/use-it-from.md)
  add_test(NAME docs_quotes_checker_catches_stale_quotes
           COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/docs/tools/check_quotes.py --self-test)
  set_tests_properties(docs_quotes_match docs_quotes_checker_catches_stale_quotes PROPERTIES
                       LABELS unit TIMEOUT 60)
endif()
