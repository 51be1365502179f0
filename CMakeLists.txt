cmake_minimum_required(VERSION 3.18)
project(facesynth VERSION 0.1.0 DESCRIPTION "Detail-preserving facial expression synthesis" LANGUAGES CXX)

option(FACESYNTH_BUILD_TESTS "Build the GoogleTest and pytest suites" ON)
option(FACESYNTH_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
option(FACESYNTH_BUILD_PYTHON "Build the pybind11 module (build/python/facesynth)" ON)
option(FACESYNTH_BUILD_FUZZERS "Build the libFuzzer targets (needs clang; see scripts/fuzz)" OFF)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)  # the core is linked into the Python module too
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
# The video decoder plugin is dlopen'ed by name (video_reader.h): every program and module built here finds it
# through its build RUNPATH; the add-on's zip puts it beside the module's bundled libraries.
set(FACESYNTH_PLUGIN_DIR ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_BUILD_RPATH ${FACESYNTH_PLUGIN_DIR})

# Blender embeds Debian's /usr/bin/python3; a pyenv python3 first on PATH must not be picked up.
if(NOT Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3)
endif()

if(FACESYNTH_BUILD_TESTS)
  enable_testing()
endif()
add_subdirectory(native)
