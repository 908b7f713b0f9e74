cmake_minimum_required(VERSION 3.22)
project(navsafe VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()

option(NAVSAFE_SANITIZE "Build with address+undefined sanitizers (scripts/sanitize.sh)" OFF)
option(NAVSAFE_TSAN "Build with the thread sanitizer (scripts/sanitize.sh)" OFF)
option(NAVSAFE_FUZZ "Build the libFuzzer targets of tests/fuzz (clang; scripts/fuzz.sh)" OFF)
option(NAVSAFE_BUILD_TESTS "Build tests" ON)
option(NAVSAFE_BUILD_BENCH "Build benchmarks" ON)
option(NAVSAFE_BUILD_AGENT "Build the learner (agent/)" ON)
option(NAVSAFE_BUILD_DDS "Build the DDS service (idl, client, server, evaluator)" ON)
# The ISA level is fixed (never -march=native) so that the determinism golden
# hash holds on every machine of this kind; -ffp-contract=off for common/.
set(NAVSAFE_ARCH "x86-64-v3" CACHE STRING "-march level for all targets")

set(NAVSAFE_WARNINGS -Wall -Wextra -Wpedantic)
add_compile_options(-march=${NAVSAFE_ARCH})
# Sanitizer builds: any report fails the test that caused it (UBSan does
# not recover; ASan and TSan abort by default).
if(NAVSAFE_SANITIZE AND NAVSAFE_TSAN)
  message(FATAL_ERROR "NAVSAFE_SANITIZE and NAVSAFE_TSAN exclude each other")
endif()
if(NAVSAFE_SANITIZE OR NAVSAFE_FUZZ)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined)
endif()
if(NAVSAFE_TSAN)
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
endif()
if(NAVSAFE_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "NAVSAFE_FUZZ needs clang (CMAKE_CXX_COMPILER=clang++)")
  endif()
  # Coverage instrumentation everywhere; the fuzz targets link the driver.
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(box2d REQUIRED)
find_package(Protobuf REQUIRED)
find_package(spdlog REQUIRED)
find_package(Threads REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(yaml-cpp REQUIRED)
include(cmake/navsafe_protobuf.cmake)

add_subdirectory(common)
if(NAVSAFE_BUILD_AGENT)
  add_subdirectory(agent)
endif()
if(NAVSAFE_BUILD_DDS)
  find_package(fastcdr REQUIRED)
  find_package(fastrtps REQUIRED)
  add_subdirectory(idl)
  add_subdirectory(client)
  add_subdirectory(server)
  add_subdirectory(evaluator)
  add_subdirectory(tools)
endif()

# The Python package (python/: pybind11 over the in-process env, the policy
# and the evaluator), on where pybind11 and Python's headers are found.
# Debian's /usr/bin/python3 (with its numpy) is the default interpreter, not
# whatever python3 comes first in PATH.
if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python 3.8 QUIET COMPONENTS Interpreter Development.Module)
if(Python_FOUND)
  find_package(pybind11 2.6 CONFIG QUIET)
endif()
option(NAVSAFE_BUILD_PYTHON "Build the Python package (python/; needs pybind11)" ${pybind11_FOUND})
if(NAVSAFE_BUILD_PYTHON AND TARGET navsafe_agent AND TARGET navsafe_evaluator)
  add_subdirectory(python)
endif()

# Examples in other languages and DDS vendors (examples/cyclone: Eclipse
# Cyclone DDS's C API, where cyclonedds-dev is installed; examples/cpp: the
# in-process C++ API of docs/use-it-from.md).
if(NAVSAFE_BUILD_DDS)
  add_subdirectory(examples)
endif()

if(NAVSAFE_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
if(NAVSAFE_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
if(NAVSAFE_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
