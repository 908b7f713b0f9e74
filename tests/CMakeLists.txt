# One GoogleTest executable per *_test.cpp; every test has a label and a
# timeout. Unit tests need no network; integration tests start processes.
include(GoogleTest)

function(navsafe_add_test_dir dir label libs)
  file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/*_test.cpp)
  foreach(src ${srcs})
    get_filename_component(name ${src} NAME_WE)
    add_executable(${name} ${src})
    target_link_libraries(${name} PRIVATE ${libs} GTest::gtest GTest::gtest_main)
    target_compile_options(${name} PRIVATE ${NAVSAFE_WARNINGS})
    target_compile_definitions(${name} PRIVATE
      NAVSAFE_SOURCE_DIR="${PROJECT_SOURCE_DIR}" NAVSAFE_BINARY_DIR="${PROJECT_BINARY_DIR}")
    gtest_discover_tests(${name} PROPERTIES LABELS ${label} TIMEOUT 120
                         DISCOVERY_TIMEOUT 60)
  endforeach()
endfunction()

navsafe_add_test_dir(common unit "navsafe::common;navsafe::cli")
if(TARGET navsafe_agent)
  navsafe_add_test_dir(agent unit "navsafe::agent")
endif()
if(TARGET navsafe_client)
  add_subdirectory(server)
endif()
if(TARGET navsafe_evaluator)
  add_subdirectory(evaluator)
endif()
if(TARGET navsafe_agent_dds)
  add_subdirectory(agent_dds)
endif()
add_subdirectory(docker)
add_subdirectory(scripts)
