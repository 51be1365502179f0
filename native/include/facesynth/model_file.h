// The model file: one versioned binary file holding a Model (model.h). No pickle, no code, ever: plain
// little-endian numbers and arrays, each section checksummed.
//
//   header (64 bytes): magic "FACESYNTH-MODEL\n" | u32 format version | u32 header bytes (64) |
//                      u64 section count | u64 file bytes | u32 CRC-32 of the section table | 20 reserved
//   section table: per section  u32 kind | u32 index | u64 offset | u64 bytes | u32 CRC-32 | u32 reserved
//   sections: kind 1 "model" (sizes, neutral points, names, pairs, analysis options, model kind), 2 neutral image,
//             3 face mask, 4 segmentation, 5 prototype (one per prototype, index = its number)
//
// Loading checks, before using or allocating anything large: the magic, the version (a future version is
// refused by name), that the file is exactly as long as the header says, every section's bounds and
// checksum, and every count and size against the limits below and against each other. A truncated,
// corrupted, foreign or future-version file gets a FileError naming the file and the problem.
#pragma once

#include <facesynth/model.h>

#include <cstdint>
#include <filesystem>
#include <istream>

namespace facesynth {

// 2: colour as luminance layers and half-size chroma; 3: the model's kind (photo or UV map) and, for UV maps,
// per-component layers and the feature vertices' 3-D positions; 4: UV maps' seams.
constexpr unsigned kModelFormatVersion = 4;
constexpr int kMaxPrototypes = 4096;

// Writes `model` atomically (temporary file beside `path`, then rename). FileError on failure.
void save_model(const Model& model, const std::filesystem::path& path);

// Reads and validates a model file. FileError on any problem.
Model load_model(const std::filesystem::path& path);

// The same from a stream of `size` bytes (`name` is what error messages call it): the fuzzer's entry.
Model read_model(std::istream& stream, std::uint64_t size, const std::filesystem::path& name);

}  // namespace facesynth
