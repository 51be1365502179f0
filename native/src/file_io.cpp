#include <facesynth/errors.h>
#include <facesynth/file_io.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <fstream>
#include <sstream>
#include <system_error>
#include <unistd.h>

namespace facesynth {
namespace fs = std::filesystem;

std::string read_file(const fs::path& path, std::uintmax_t max_bytes) {
  std::error_code error;
  if (!fs::is_regular_file(path, error)) throw FileError(path, fs::exists(path) ? "not a regular file" : "no such file");
  const auto size = fs::file_size(path, error);
  if (error) throw FileError(path, "cannot read its size: " + error.message());
  if (size > max_bytes)
    throw FileError(path, "file is " + std::to_string(size) + " bytes, more than the limit of " +
                              std::to_string(max_bytes));
  std::ifstream stream(path, std::ios::binary);
  if (!stream) throw FileError(path, std::string("cannot open: ") + std::strerror(errno));
  std::string contents(static_cast<size_t>(size), '\0');
  stream.read(contents.data(), static_cast<std::streamsize>(size));
  if (stream.gcount() != static_cast<std::streamsize>(size)) throw FileError(path, "read failed");
  return contents;
}

namespace {

fs::path folder_of(const fs::path& path) { return path.has_parent_path() ? path.parent_path() : fs::path("."); }

void check_folder(const fs::path& path) {
  const fs::path folder = folder_of(path);
  std::error_code error;
  if (!fs::is_directory(folder, error)) throw FileError(path, "folder " + folder.string() + " does not exist");
  if (::access(folder.c_str(), W_OK) != 0) throw FileError(path, "folder " + folder.string() + " is not writable");
}

// A unique hidden name beside `path`; it keeps the extension, as image writers pick the format from it.
fs::path temporary_beside(const fs::path& path) {
  static std::atomic<unsigned> counter{0};
  return folder_of(path) / (".facesynth-" + std::to_string(::getpid()) + "-" + std::to_string(counter++) + "-" +
                            path.filename().string());
}

}  // namespace

void check_destination(const fs::path& path) {
  check_folder(path);
  const fs::path probe = temporary_beside(path);
  std::ofstream stream(probe, std::ios::binary | std::ios::trunc);
  if (!stream) throw FileError(path, std::string("cannot create files in its folder: ") + std::strerror(errno));
  stream.close();
  std::error_code error;
  fs::remove(probe, error);
}

void write_atomically(const fs::path& path, const std::function<void(const fs::path&)>& write_to) {
  check_folder(path);
  std::error_code error;
  const fs::path temporary = temporary_beside(path);
  try {
    write_to(temporary);
    fs::rename(temporary, path);
  } catch (const FileError&) {
    fs::remove(temporary, error);
    throw;
  } catch (const std::exception& failure) {
    fs::remove(temporary, error);
    throw FileError(path, std::string("cannot write: ") + failure.what());
  }
}

void write_file_atomically(const fs::path& path, const std::string& contents) {
  write_atomically(path, [&](const fs::path& temporary) {
    std::ofstream stream(temporary, std::ios::binary | std::ios::trunc);
    if (!stream) throw FileError(path, std::string("cannot create: ") + std::strerror(errno));
    stream.write(contents.data(), static_cast<std::streamsize>(contents.size()));
    stream.close();
    if (!stream) throw FileError(path, "write failed (disk full?)");
  });
}

}  // namespace facesynth
