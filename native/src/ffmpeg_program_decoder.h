// Decoding through the ffmpeg and ffprobe programs, for a system where no decoder plugin loads (no FFmpeg
// libraries of a release a plugin was built for, such as FFmpeg 6 or a Blender with FFmpeg built in):
// ffprobe tells the stream's size, rate and each frame's time (from its packets, without decoding) and
// ffmpeg decodes to raw RGB over a pipe, converting as the plugin does (bicubic, accurate rounding, BT.601,
// no auto-rotation), so both give the same pixels. Internal to the core (video_reader.cpp).
#pragma once

#include "video_decoder_plugin.h"

#include <filesystem>
#include <memory>
#include <string>

namespace facesynth::detail {

// The decoder for `video`, or nullptr with `reason` set: `missing` true when ffmpeg or ffprobe is not on
// PATH, false when they ran and could not read the file (then `reason` is what they said).
std::unique_ptr<video_plugin::Decoder> open_with_ffmpeg_program(const std::filesystem::path& video, std::string& reason,
                                                                bool& missing);

}  // namespace facesynth::detail
