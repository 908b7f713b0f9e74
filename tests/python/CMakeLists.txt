# The Python package's tests (pytest, Debian's python3-pytest), one ctest
# test per file so that ctest -j runs them side by side and .ci/run's final
# ctest line counts them. They import the package from build/python with
# the interpreter the package was built for (Debian's /usr/bin/python3), in
# the source tree (checkpoints and configs by relative path).
# pytest's exit status 5 ("no tests collected") fails the ctest test: every
# file here has tests, so collecting none means something is broken.
file(GLOB NAVSAFE_PYTESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.py)
execute_process(COMMAND ${Python_EXECUTABLE} -c "import pytest"
                RESULT_VARIABLE NAVSAFE_NO_PYTEST OUTPUT_QUIET ERROR_QUIET)
execute_process(COMMAND ${Python_EXECUTABLE} -c "import torch"
                RESULT_VARIABLE NAVSAFE_NO_TORCH OUTPUT_QUIET ERROR_QUIET)
if(NAVSAFE_NO_PYTEST)
  message(STATUS "navsafe: ${Python_EXECUTABLE} has no pytest: the Python tests are not registered "
                 "(Debian: python3-pytest)")
  return()
endif()
foreach(t ${NAVSAFE_PYTESTS})
  get_filename_component(name ${t} NAME_WE)
  if(name STREQUAL "test_ppo_torch" AND NAVSAFE_NO_TORCH)
    message(STATUS "navsafe: no torch for ${Python_EXECUTABLE}: ${name} not registered "
                   "(Debian: python3-torch)")
    continue()
  endif()
  add_test(NAME python_${name}
           COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider ${t}
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  # The PPO test trains for ~15 s of CPU: room for a loaded machine.
  if(name STREQUAL "test_ppo_torch")
    set(timeout 900)
  else()
    set(timeout 300)
  endif()
  # A file whose every test skipped (e.g. connect without the DDS service)
  # shows as skipped in ctest, not as passed.
  set_tests_properties(python_${name} PROPERTIES
    SKIP_REGULAR_EXPRESSION "\n[0-9]+ skipped in [0-9.]+s"
    LABELS python TIMEOUT ${timeout}
    ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;NAVSAFE_BINARY_DIR=${PROJECT_BINARY_DIR};NAVSAFE_SOURCE_DIR=${PROJECT_SOURCE_DIR};PYTHONDONTWRITEBYTECODE=1;OMP_NUM_THREADS=1")
endforeach()
