# Checks of docker/ and of the generated docs (no Docker engine needed):
#   docker_compose_config  every compose file (and the documented overlays)
#                          through Debian's `docker-compose config -q`;
#   docker_references      build contexts, Dockerfiles, COPY sources, config
#                          files, volume sources and paths inside commands
#                          exist; external images pinned by tag; the docker
#                          configs parse against their protos;
#   docker_cli_flags       every --flag and subcommand the compose commands
#                          pass to a navsafe program is in its sources;
#   docker_monitoring      Grafana dashboard JSON and provisioning YAML,
#                          Prometheus config;
#   docker_qos             the container QoS file derived from
#                          configs/qos/navsafe_qos.xml is UDP-only and equal
#                          to it everywhere else;
#   docs_configuration_fresh (docs/CMakeLists.txt) docs/configuration.md
#                          matches the .proto comments.

# The configs of docker/configs/ through the real loaders (where the server
# and the learner are built).
if(TARGET navsafe_server AND TARGET navsafe_agent)
  add_executable(docker_configs_test docker_configs_test.cpp)
  target_link_libraries(docker_configs_test PRIVATE navsafe::server navsafe::agent GTest::gtest
                        GTest::gtest_main)
  target_compile_options(docker_configs_test PRIVATE ${NAVSAFE_WARNINGS})
  target_compile_definitions(docker_configs_test PRIVATE NAVSAFE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(docker_configs_test PROPERTIES LABELS unit TIMEOUT 60
                       DISCOVERY_TIMEOUT 60)
endif()

# The configuration reference generator and its descriptor set.
add_subdirectory(${PROJECT_SOURCE_DIR}/docs ${PROJECT_BINARY_DIR}/docs)

find_package(Python3 COMPONENTS Interpreter)
find_program(NAVSAFE_DOCKER_COMPOSE docker-compose)
if(NOT Python3_FOUND)
  # The checks are Python; say so as a failing test rather than break the
  # configure (scripts/setup.sh installs docker-compose, which pulls python3).
  add_test(NAME docker_checks_need_python3 COMMAND ${CMAKE_COMMAND} -E false)
  set_tests_properties(docker_checks_need_python3 PROPERTIES LABELS unit)
  return()
endif()

# Parses text-format config files against a message of the descriptor set.
add_executable(navsafe-check-pbtxt check_pbtxt.cpp)
target_link_libraries(navsafe-check-pbtxt PRIVATE protobuf::libprotobuf)
target_compile_options(navsafe-check-pbtxt PRIVATE ${NAVSAFE_WARNINGS})
add_dependencies(navsafe-check-pbtxt navsafe_config_desc)

set(_script ${CMAKE_CURRENT_SOURCE_DIR}/check_docker.py)
set(_common --repo ${PROJECT_SOURCE_DIR})

if(NAVSAFE_DOCKER_COMPOSE)
  set(_compose --docker-compose ${NAVSAFE_DOCKER_COMPOSE})
else()
  # Reported as a failure by the test itself (setup.sh installs it).
  set(_compose --docker-compose docker-compose)
endif()

add_test(NAME docker_compose_config
         COMMAND Python3::Interpreter ${_script} ${_common} ${_compose} compose)
add_test(NAME docker_references
         COMMAND Python3::Interpreter ${_script} ${_common} ${_compose}
                 --check-pbtxt $<TARGET_FILE:navsafe-check-pbtxt>
                 --descriptor-set ${NAVSAFE_CONFIG_DESC} references)
add_test(NAME docker_cli_flags
         COMMAND Python3::Interpreter ${_script} ${_common} ${_compose} cli)
add_test(NAME docker_monitoring
         COMMAND Python3::Interpreter ${_script} ${_common} monitoring)
add_test(NAME docker_qos COMMAND Python3::Interpreter ${_script} ${_common} qos)
add_test(NAME docker_check_selftest
         COMMAND Python3::Interpreter ${_script} ${_common} ${_compose} selftest)
set_tests_properties(docker_compose_config docker_references docker_cli_flags docker_monitoring
                     docker_qos docker_check_selftest PROPERTIES LABELS unit TIMEOUT 120)
