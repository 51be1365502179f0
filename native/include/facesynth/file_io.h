// Small file helpers shared by every writer: whole-file reads with a size limit and atomic writes.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>

namespace facesynth {

// Reads a whole file; FileError when it is missing, unreadable or larger than `max_bytes`.
std::string read_file(const std::filesystem::path& path, std::uintmax_t max_bytes);

// Writes a file atomically: `write_to` fills a temporary path in the same folder, which is then renamed over
// `path`, so readers never see a half-written file. On any failure the temporary is removed and FileError
// (naming `path`) is thrown; a missing or read-only folder fails before anything is written.
void write_atomically(const std::filesystem::path& path,
                      const std::function<void(const std::filesystem::path& temporary)>& write_to);

// Checks, before any long work, that `path` could be written: its folder exists and a file can be created
// in it (probed by creating and removing one, which also catches read-only mounts and root-proof folders
// like /proc). FileError naming `path` otherwise.
void check_destination(const std::filesystem::path& path);

// write_atomically for text or bytes already in memory.
void write_file_atomically(const std::filesystem::path& path, const std::string& contents);

}  // namespace facesynth
