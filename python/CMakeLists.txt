# navsafe's Python package: build/python/navsafe/ holds the extension
# (_navsafe.cpython-*.so) and the package's Python files, so that
#   PYTHONPATH=build/python /usr/bin/python3 -c "import navsafe"
# works right after scripts/build.sh; `cmake --install` puts the same
# package under NAVSAFE_PYTHON_INSTALL_DIR.
if(NOT pybind11_FOUND)
  message(FATAL_ERROR "NAVSAFE_BUILD_PYTHON=ON needs pybind11 (Debian: pybind11-dev python3-dev)")
endif()

set(NAVSAFE_PYTHON_PKG_DIR ${PROJECT_BINARY_DIR}/python/navsafe)
set(NAVSAFE_PYTHON_INSTALL_DIR "lib/python3/dist-packages"
    CACHE STRING "Where cmake --install puts the navsafe package (relative to the prefix)")

pybind11_add_module(navsafe_python MODULE src/module.cpp)
set_target_properties(navsafe_python PROPERTIES OUTPUT_NAME _navsafe
                      LIBRARY_OUTPUT_DIRECTORY ${NAVSAFE_PYTHON_PKG_DIR})
target_link_libraries(navsafe_python PRIVATE navsafe::agent navsafe::evaluator)
target_compile_options(navsafe_python PRIVATE ${NAVSAFE_WARNINGS})
# navsafe.connect(): the same env over lockstep servers (agent::DdsBackend).
if(TARGET navsafe_agent_dds)
  target_link_libraries(navsafe_python PRIVATE navsafe::agent_dds)
  target_compile_definitions(navsafe_python PRIVATE NAVSAFE_PY_WITH_DDS=1)
endif()

# Every static library of the project linked into the module is built as
# position-independent code (a shared object cannot hold non-PIC code).
function(navsafe_python_pic target)
  if(NOT TARGET ${target})
    return()
  endif()
  get_target_property(real ${target} ALIASED_TARGET)
  if(real)
    set(target ${real})
  endif()
  get_target_property(imported ${target} IMPORTED)
  get_target_property(type ${target} TYPE)
  get_property(seen GLOBAL PROPERTY NAVSAFE_PYTHON_PIC_SEEN)
  if(imported OR NOT type STREQUAL "STATIC_LIBRARY" OR target IN_LIST seen)
    return()
  endif()
  set_property(GLOBAL APPEND PROPERTY NAVSAFE_PYTHON_PIC_SEEN ${target})
  set_property(TARGET ${target} PROPERTY POSITION_INDEPENDENT_CODE ON)
  get_target_property(libs ${target} LINK_LIBRARIES)
  if(libs)
    foreach(l ${libs})
      string(REGEX REPLACE "^\\$<LINK_ONLY:(.*)>$" "\\1" l "${l}")
      navsafe_python_pic(${l})
    endforeach()
  endif()
endfunction()
get_target_property(NAVSAFE_PY_LIBS navsafe_python LINK_LIBRARIES)
foreach(l ${NAVSAFE_PY_LIBS})
  navsafe_python_pic(${l})
endforeach()

# The package's Python files, copied next to the extension at build time.
file(GLOB NAVSAFE_PY_SRCS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/navsafe/*.py)
set(NAVSAFE_PY_OUTS "")
foreach(f ${NAVSAFE_PY_SRCS})
  get_filename_component(n ${f} NAME)
  add_custom_command(OUTPUT ${NAVSAFE_PYTHON_PKG_DIR}/${n}
                     COMMAND ${CMAKE_COMMAND} -E copy_if_different ${f} ${NAVSAFE_PYTHON_PKG_DIR}/${n}
                     DEPENDS ${f})
  list(APPEND NAVSAFE_PY_OUTS ${NAVSAFE_PYTHON_PKG_DIR}/${n})
endforeach()
# Where the package finds configs/ (profiles by name): the source tree here,
# the installed copy after cmake --install.
# (relative to the package, so that an installed tree can move).
file(RELATIVE_PATH NAVSAFE_PY_CONFIG_DIR ${NAVSAFE_PYTHON_PKG_DIR} ${PROJECT_SOURCE_DIR}/configs)
configure_file(paths.py.in ${NAVSAFE_PYTHON_PKG_DIR}/_paths.py @ONLY)
add_custom_target(navsafe_python_files ALL DEPENDS ${NAVSAFE_PY_OUTS})
add_dependencies(navsafe_python navsafe_python_files)

install(TARGETS navsafe_python LIBRARY DESTINATION ${NAVSAFE_PYTHON_INSTALL_DIR}/navsafe)
install(FILES ${NAVSAFE_PY_SRCS} DESTINATION ${NAVSAFE_PYTHON_INSTALL_DIR}/navsafe)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/configs/profiles DESTINATION share/navsafe/configs)
file(RELATIVE_PATH NAVSAFE_PY_CONFIG_DIR /prefix/${NAVSAFE_PYTHON_INSTALL_DIR}/navsafe
     /prefix/share/navsafe/configs)
configure_file(paths.py.in ${CMAKE_CURRENT_BINARY_DIR}/install/_paths.py @ONLY)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/install/_paths.py
        DESTINATION ${NAVSAFE_PYTHON_INSTALL_DIR}/navsafe)
