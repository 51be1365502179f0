// The two error kinds every layer maps: the CLI to exit code 1 with one line on stderr, the Python module to
// ValueError (InvalidArgument) and OSError (FileError). Anything else escaping the core is a RuntimeError.
#pragma once

#include <filesystem>
#include <stdexcept>
#include <string>

namespace facesynth {

// A bad argument value: wrong shape, count, range or option. The message states the limit.
class InvalidArgument : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

// A file or folder that cannot be read, parsed or written. The message starts with the path.
class FileError : public std::runtime_error {
 public:
  FileError(const std::filesystem::path& path, const std::string& problem)
      : std::runtime_error(path.string() + ": " + problem), path_(path) {}
  const std::filesystem::path& path() const noexcept { return path_; }

 private:
  std::filesystem::path path_;
};

}  // namespace facesynth
