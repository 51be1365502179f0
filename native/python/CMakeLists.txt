find_package(Python3 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 2.6 REQUIRED CONFIG)

# The compiled module is private (facesynth._facesynth); the package in facesynth/ re-exports it, as
# pybind11's scikit_build_example does. Everything lands in build/python/facesynth.
set(FACESYNTH_PYTHON_DIR ${CMAKE_BINARY_DIR}/python/facesynth)
pybind11_add_module(_facesynth module.cpp files_binding.cpp model_binding.cpp pyramid_binding.cpp
                    synthesis_options_binding.cpp uv_binding.cpp performance_binding.cpp)
target_link_libraries(_facesynth PRIVATE facesynth_core)
set_target_properties(_facesynth PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${FACESYNTH_PYTHON_DIR})
foreach(file __init__.py __init__.pyi py.typed)
  configure_file(facesynth/${file} ${FACESYNTH_PYTHON_DIR}/${file} COPYONLY)
endforeach()
