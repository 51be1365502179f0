// The interface between the core's VideoReader (video_reader.cpp) and the FFmpeg decoder plugins
// (video/ffmpeg_decoder.cpp, built as libfacesynth_video_avformat<MAJOR>.so once per FFmpeg release). A plugin is
// loaded with dlopen on first use, so the core and the Python module load on a system without FFmpeg's
// libraries (a Blender built with FFmpeg inside); there the ffmpeg program decodes through the same interface
// (ffmpeg_program_decoder.h). All sides are built by one compiler from one tree (the zip's in Debian 11), so a
// C++ vtable crosses the boundary; errors come back as text, never as exceptions.
#pragma once

#include <cstddef>
#include <cstdint>

namespace facesynth::video_plugin {

// Bumped whenever Decoder or the entry point changes: a stale plugin beside a newer module is refused.
constexpr int kInterfaceVersion = 1;

class Decoder {
 public:
  virtual ~Decoder() = default;
  virtual int width() const = 0;
  virtual int height() const = 0;
  virtual double fps() const = 0;
  // The container's frame count, or an estimate from its duration; 0 when it tells neither.
  virtual std::int64_t frame_count_estimate() const = 0;
  // Decodes the next frame into `rgb`: height() rows of width() * 3 bytes (R, G, B), `stride` bytes apart.
  // `time`: the frame's presentation time in seconds from the stream's first frame. Returns 1 for a frame,
  // 0 at the end of the stream, -1 on a decoding error (then error() says why).
  virtual int next(std::uint8_t* rgb, std::ptrdiff_t stride, double* time) = 0;
  virtual const char* error() const = 0;
};

}  // namespace facesynth::video_plugin

// The plugin's one exported symbol. Returns a decoder the caller deletes, or nullptr with the reason written
// into `error` (NUL-terminated, at most error_size bytes) when `path` is not a readable video or
// `interface_version` is not the plugin's.
extern "C" facesynth::video_plugin::Decoder* facesynth_video_open(int interface_version, const char* path, char* error,
                                                                  std::size_t error_size);
