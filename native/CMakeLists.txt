find_package(Eigen3 3.3 REQUIRED NO_MODULE)
# Only OpenCV's core and imgproc: image files go through libpng, libjpeg, libtiff and OpenEXR directly, since
# imgcodecs links GDAL, poppler and a hundred more libraries the add-on's zip would have to carry.
find_package(OpenCV 4 QUIET COMPONENTS core imgproc)
if(NOT OpenCV_FOUND)
  # Debian's libopencv-core-dev and libopencv-imgproc-dev alone have no CMake package (libopencv-dev has, and
  # pulls every OpenCV module with VTK, GDAL and Qt): their headers and two libraries are all the core needs.
  find_path(OpenCV_INCLUDE_DIRS opencv2/core.hpp PATH_SUFFIXES opencv4 REQUIRED)
  find_library(OpenCV_core_LIBRARY opencv_core REQUIRED)
  find_library(OpenCV_imgproc_LIBRARY opencv_imgproc REQUIRED)
  add_library(facesynth_opencv INTERFACE)
  target_include_directories(facesynth_opencv INTERFACE ${OpenCV_INCLUDE_DIRS})
  target_link_libraries(facesynth_opencv INTERFACE ${OpenCV_imgproc_LIBRARY} ${OpenCV_core_LIBRARY})
  set(OpenCV_LIBS facesynth_opencv)
  message(STATUS "OpenCV core and imgproc: ${OpenCV_INCLUDE_DIRS}, ${OpenCV_core_LIBRARY}")
endif()
find_package(dlib REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 2 REQUIRED CONFIG)
find_package(ZLIB REQUIRED)
find_package(PNG REQUIRED)
find_package(JPEG REQUIRED)
find_package(PkgConfig REQUIRED)
find_package(TIFF 4.5 REQUIRED)  # 4.5: per-handle error handlers (TIFFOpenOptions)
if(TIFF_LIBRARY MATCHES "[.]a$")
  # A static libtiff (the zip's, Debian 12's built in Debian 11 by scripts/build-modules-debian11): the libraries
  # of its codecs too, as its pkg-config file lists them.
  pkg_check_modules(TIFF_STATIC REQUIRED libtiff-4)
  list(REMOVE_ITEM TIFF_STATIC_STATIC_LIBRARIES tiff)
  set_property(TARGET TIFF::TIFF APPEND PROPERTY INTERFACE_LINK_LIBRARIES ${TIFF_STATIC_STATIC_LIBRARIES})
endif()
find_package(OpenEXR 3 QUIET CONFIG)
if(OpenEXR_FOUND)
  set(FACESYNTH_OPENEXR OpenEXR::OpenEXR)
else()
  find_package(OpenEXR 2.5 REQUIRED CONFIG)  # Debian 11's (the zip's build): the library was IlmImf
  set(FACESYNTH_OPENEXR OpenEXR::IlmImf)
endif()
pkg_check_modules(FFTW3F REQUIRED IMPORTED_TARGET fftw3f)

# --- the video decoder plugin (src/video_decoder_plugin.h): FFmpeg is loaded only when a video is read ---------
add_subdirectory(video)

# --- the core: C++ only, no Python, no Blender --------------------------------------------------------------
# The ARKit basis table is compiled in (a raw string), so neither the CLI nor the module looks for a data file.
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/data/arkit_basis.json FACESYNTH_ARKIT_BASIS_JSON)
configure_file(src/arkit_basis_data.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/generated/arkit_basis_data.cpp @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS data/arkit_basis.json)
add_library(facesynth_core STATIC
  src/arkit_basis.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/generated/arkit_basis_data.cpp
  src/arkit_performance.cpp
  src/arkit_solver.cpp
  src/arkit_take.cpp
  src/alignment.cpp
  src/colour.cpp
  src/evaluation.cpp
  src/exr_codec.cpp
  src/face_layout.cpp
  src/fft.cpp
  src/file_io.cpp
  src/image_decoders.cpp
  src/image_encoders.cpp
  src/image_io.cpp
  src/landmark_detector.cpp
  src/model.cpp
  src/model_file.cpp
  src/neutral_choice.cpp
  src/number_text.cpp
  src/option_table.cpp
  src/points.cpp
  src/post_warp_gain.cpp
  src/prototype_set.cpp
  src/region_weights.cpp
  src/segmentation.cpp
  src/steerable_pyramid.cpp
  src/synthesis.cpp
  src/energy_restoring.cpp
  src/layer_accumulation.cpp
  src/post_warp_compensation.cpp
  src/sigma_matched_pick.cpp
  src/weights_shaping.cpp
  src/synthesis_options.cpp
  src/tiff_codec.cpp
  src/uv_analysis.cpp
  src/uv_maps.cpp
  src/uv_prototype_set.cpp
  src/lanczos_remap.cpp
  src/thin_plate_spline.cpp
  src/warp_map.cpp
  src/video_reader.cpp
  src/ffmpeg_program_decoder.cpp
  src/child_process.cpp
  src/face_track.cpp
  src/face_tracking.cpp
  src/one_euro_filter.cpp
  src/retargeting.cpp
  src/animation.cpp
  src/prototype_picking.cpp
  src/video_evaluation.cpp
  src/video_writer.cpp
)
add_dependencies(facesynth_core facesynth_video)
target_include_directories(facesynth_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# GCC 12 reports a false -Wstringop-overread inside Eigen's umeyama (Eigen bug 2597).
# No floating-point contraction: FMA-capable and older CPUs (and the two builds of the SIMD loops in
# layer_accumulation.cpp) must compute bit-identical frames, as render farms mix machines.
# GCC before 12 splits every unaligned 256-bit load and store of the AVX2 loops in two (its generic tuning then):
# the zip's build (gcc 10) ran the post-warp's remap 1.4x slower for it. Loads are loads: frames unchanged.
target_compile_options(facesynth_core PRIVATE -Wall -Wextra -ffp-contract=off
  $<$<CXX_COMPILER_ID:GNU>:-Wno-stringop-overread -mno-avx256-split-unaligned-load -mno-avx256-split-unaligned-store>)
target_compile_definitions(facesynth_core PUBLIC FACESYNTH_VERSION="${PROJECT_VERSION}")
target_link_libraries(facesynth_core
  PUBLIC Eigen3::Eigen ${OpenCV_LIBS}
  PRIVATE dlib::dlib nlohmann_json::nlohmann_json PkgConfig::FFTW3F ZLIB::ZLIB PNG::PNG JPEG::JPEG TIFF::TIFF
          ${FACESYNTH_OPENEXR} ${CMAKE_DL_LIBS})

# --- the evaluations' reports (report.json, .md, .html, montages, figures): presentation above the core --------
add_library(facesynth_report STATIC report/evaluation_report.cpp report/video_evaluation_report.cpp)
target_include_directories(facesynth_report PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/report/include)
target_compile_options(facesynth_report PRIVATE -Wall -Wextra)
target_link_libraries(facesynth_report PUBLIC facesynth_core PRIVATE nlohmann_json::nlohmann_json)

# --- the command-line tool -------------------------------------------------------------------------------------
add_executable(facesynth cli/main.cpp cli/command_line.cpp cli/images.cpp cli/model_commands.cpp
                         cli/performance_commands.cpp
                         cli/photo_commands.cpp)
target_link_libraries(facesynth PRIVATE facesynth_report facesynth_core nlohmann_json::nlohmann_json CLI11::CLI11)
target_compile_options(facesynth PRIVATE -Wall -Wextra)

if(FACESYNTH_BUILD_PYTHON)
  add_subdirectory(python)
endif()
if(FACESYNTH_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(FACESYNTH_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
if(FACESYNTH_BUILD_FUZZERS)
  add_subdirectory(fuzz)
endif()
