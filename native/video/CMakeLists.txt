# The video decoder plugin (../src/video_decoder_plugin.h), named after the FFmpeg it links:
# libfacesynth_video_avformat<MAJOR>.so, so plugins for several FFmpeg releases sit side by side and the core
# picks the newest one whose libraries load (video_reader.cpp). Part of the main build, and a project of its
# own too, so scripts/build-modules-debian11 can build it again against another FFmpeg's headers and
# libraries (PKG_CONFIG_LIBDIR and PKG_CONFIG_SYSROOT_DIR pointing at that FFmpeg's unpacked -dev packages).
cmake_minimum_required(VERSION 3.18)
if(CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR)
  project(facesynth_video LANGUAGES CXX)
  set(CMAKE_CXX_STANDARD 17)
  set(CMAKE_CXX_STANDARD_REQUIRED ON)
  if(NOT CMAKE_BUILD_TYPE)
    set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
  endif()
  set(FACESYNTH_PLUGIN_DIR ${CMAKE_BINARY_DIR}/lib)
endif()

find_package(PkgConfig REQUIRED)
pkg_check_modules(FFMPEG REQUIRED IMPORTED_TARGET libavformat libavcodec libswscale libavutil)
string(REGEX MATCH "^[0-9]+" FACESYNTH_AVFORMAT_MAJOR "${FFMPEG_libavformat_VERSION}")
if(NOT FACESYNTH_AVFORMAT_MAJOR)
  message(FATAL_ERROR "cannot tell libavformat's major version from '${FFMPEG_libavformat_VERSION}'")
endif()
message(STATUS "video plugin: FFmpeg's libavformat ${FFMPEG_libavformat_VERSION}")

add_library(facesynth_video MODULE ffmpeg_decoder.cpp)
set_target_properties(facesynth_video PROPERTIES PREFIX lib OUTPUT_NAME facesynth_video_avformat${FACESYNTH_AVFORMAT_MAJOR}
                      LIBRARY_OUTPUT_DIRECTORY ${FACESYNTH_PLUGIN_DIR})
target_link_libraries(facesynth_video PRIVATE PkgConfig::FFMPEG)
target_compile_options(facesynth_video PRIVATE -Wall -Wextra)

add_executable(facesynth_video_probe video_probe.cpp)
target_link_libraries(facesynth_video_probe PRIVATE ${CMAKE_DL_LIBS})
target_compile_options(facesynth_video_probe PRIVATE -Wall -Wextra)
