# libFuzzer targets (clang only): configure a separate build with
#   CXX=clang++-14 cmake -S . -B build-fuzz -DFACESYNTH_BUILD_FUZZERS=ON ...   (scripts/fuzz does this)
foreach(name pts prototypes_json model_file image_decoders arkit_take)
  add_executable(${name}_fuzz ${name}_fuzz.cpp)
  target_link_libraries(${name}_fuzz PRIVATE facesynth_core)
  target_include_directories(${name}_fuzz PRIVATE ${PROJECT_SOURCE_DIR}/native/src)  # private decoder header
  target_link_options(${name}_fuzz PRIVATE -fsanitize=fuzzer)
endforeach()
