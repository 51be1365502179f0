#include <facesynth/errors.h>
#include <facesynth/file_io.h>

#include "test_support.h"

namespace facesynth {
namespace {

size_t entries_in(const std::filesystem::path& folder) {
  return static_cast<size_t>(std::distance(std::filesystem::directory_iterator(folder), {}));
}

TEST(WriteAtomically, ReplacesWholeFilesAndLeavesNothingOnFailure) {
  testing::TemporaryFolder folder;
  const auto path = folder.path() / "out.txt";
  write_file_atomically(path, "first");
  write_file_atomically(path, "second");
  EXPECT_EQ(read_file(path, 100), "second");
  EXPECT_THROW(write_atomically(path, [](const std::filesystem::path& temporary) {
                 write_file_atomically(temporary, "partial");
                 throw std::runtime_error("disk on fire");
               }),
               FileError);
  EXPECT_EQ(read_file(path, 100), "second");  // the old file survives
  EXPECT_EQ(entries_in(folder.path()), 1u);   // and no temporary is left behind
}

TEST(WriteAtomically, NamesMissingAndUnwritableFolders) {
  try {
    write_file_atomically("/nonexistent-folder/out.txt", "x");
    FAIL();
  } catch (const FileError& error) {
    EXPECT_NE(std::string(error.what()).find("does not exist"), std::string::npos) << error.what();
  }
  EXPECT_THROW(write_file_atomically("/proc/facesynth-out.txt", "x"), FileError);
}

TEST(ReadFile, EnforcesTheSizeLimit) {
  testing::TemporaryFolder folder;
  write_file_atomically(folder.path() / "big", std::string(1000, 'x'));
  EXPECT_THROW(read_file(folder.path() / "big", 999), FileError);
  EXPECT_EQ(read_file(folder.path() / "big", 1000).size(), 1000u);
  EXPECT_THROW(read_file(folder.path(), 1000), FileError);  // a folder
}

}  // namespace
}  // namespace facesynth
