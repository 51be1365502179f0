# The module for another Python than the build system's (the add-on's zip, built in Debian 11 for Blender's
# Python 3.11 and 3.13: scripts/build-modules-debian11): that Python's headers and its extension modules' ABI
# tag instead of an interpreter, since a module links no libpython.
set(FACESYNTH_PYTHON_HEADERS "" CACHE STRING "Python.h's and pyconfig.h's folders (a list) of the Python to build for")
set(FACESYNTH_PYTHON_SOABI "" CACHE STRING "that Python's SOABI, such as cpython-311-x86_64-linux-gnu")

set(FACESYNTH_BINDINGS module.cpp files_binding.cpp model_binding.cpp pyramid_binding.cpp
                       option_tables_binding.cpp uv_binding.cpp performance_binding.cpp
                       arkit_binding.cpp)
if(FACESYNTH_PYTHON_HEADERS)
  if(NOT FACESYNTH_PYTHON_SOABI MATCHES "^cpython-[0-9]+-")
    message(FATAL_ERROR "FACESYNTH_PYTHON_HEADERS needs FACESYNTH_PYTHON_SOABI (such as cpython-311-x86_64-linux-gnu), "
                        "not '${FACESYNTH_PYTHON_SOABI}'")
  endif()
  set(PYBIND11_NOPYTHON ON)
  find_package(pybind11 2.6 REQUIRED CONFIG)
  # What pybind11_add_module does, by hand: no lib prefix, the ABI's suffix, hidden symbols, stripped.
  add_library(_facesynth MODULE ${FACESYNTH_BINDINGS})
  target_include_directories(_facesynth SYSTEM PRIVATE ${FACESYNTH_PYTHON_HEADERS})
  target_link_libraries(_facesynth PRIVATE pybind11::headers)
  set_target_properties(_facesynth PROPERTIES PREFIX "" SUFFIX ".${FACESYNTH_PYTHON_SOABI}.so"
                        CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
  target_link_options(_facesynth PRIVATE $<$<CONFIG:Release>:-s>)
else()
  find_package(Python3 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
  find_package(pybind11 2.6 REQUIRED CONFIG)
  pybind11_add_module(_facesynth ${FACESYNTH_BINDINGS})
endif()

# The compiled module is private (facesynth._facesynth); the package in facesynth/ re-exports it, as
# pybind11's scikit_build_example does. Everything lands in build/python/facesynth.
set(FACESYNTH_PYTHON_DIR ${CMAKE_BINARY_DIR}/python/facesynth)
# Libraries linked statically (the zip's OpenCV, dlib and libtiff) stay private to the module: Blender's own
# OpenCV and libtiff cannot bind to them, nor they to it.
target_link_libraries(_facesynth PRIVATE facesynth_report facesynth_core -Wl,--exclude-libs,ALL)
set_target_properties(_facesynth PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${FACESYNTH_PYTHON_DIR})
foreach(file __init__.py __init__.pyi py.typed)
  configure_file(facesynth/${file} ${FACESYNTH_PYTHON_DIR}/${file} COPYONLY)
endforeach()
