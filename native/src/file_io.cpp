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

void write_atomically(const fs::path& path, const std::function<void(const fs::path&)>& write_to) {
  const fs::path folder = path.has_parent_path() ? path.parent_path() : fs::path(".");
  std::error_code error;
  if (!fs::is_directory(folder, error)) throw FileError(path, "folder " + folder.string() + " does not exist");
  if (::access(folder.c_str(), W_OK) != 0) throw FileError(path, "folder " + folder.string() + " is not writable");
  static std::atomic<unsigned> counter{0};
  // The temporary keeps the extension: image writers pick the format from it.
  const fs::path temporary = folder / (".facesynth-" + std::to_string(::getpid()) + "-" +
                                       std::to_string(counter++) + "-" + path.filename().string());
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
