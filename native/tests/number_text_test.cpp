#include "../src/number_text.h"

#include <gtest/gtest.h>

#include <charconv>
#include <cstring>
#include <limits>
#include <random>
#include <string>

namespace {

using facesynth::detail::parse_double_with_c_library;
using facesynth::detail::shortest_text_with_c_library;

std::string to_chars_text(double value) {
  char buffer[64];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, value);
  return std::string(buffer, result.ptr);
}

// The zip's build (gcc 10) uses the C library's versions: they must write and read what std's do here.
TEST(NumberText, TheCLibraryWritesWhatToCharsWrites) {
  const double special[] = {0.0, -0.0, 1.0, -1.0, 0.1, 100.0, 1e21, 1e22, 1e-7, 123.456, 1234567.0, 5e-324,
                            2.2250738585072014e-308, std::numeric_limits<double>::max(), 0.30000000000000004,
                            412.5, -17.25, 1e15, 1e16, 123456789012345678.0, 3.0e-5};
  for (double value : special) EXPECT_EQ(shortest_text_with_c_library(value), to_chars_text(value)) << value;
  std::mt19937_64 random(7);
  std::uniform_real_distribution<double> pixels(-50.0, 5000.0);
  std::uniform_int_distribution<std::uint64_t> bits;
  for (int i = 0; i < 20000; ++i) {
    const double pixel = pixels(random);
    EXPECT_EQ(shortest_text_with_c_library(pixel), to_chars_text(pixel));
    double any;
    const std::uint64_t pattern = bits(random);
    std::memcpy(&any, &pattern, sizeof any);
    if (std::isfinite(any)) EXPECT_EQ(shortest_text_with_c_library(any), to_chars_text(any)) << any;
  }
}

TEST(NumberText, TheCLibraryReadsWhatFromCharsReads) {
  for (const std::string text : {"412.5", "-17.25 3", "1e3x", ".5", "0x10", "-0x1p3", "1e-7", "123456.789e-3"}) {
    double mine = -1, theirs = -2;
    const char* stop = parse_double_with_c_library(text.data(), text.data() + text.size(), mine);
    const auto result = std::from_chars(text.data(), text.data() + text.size(), theirs);
    ASSERT_NE(stop, nullptr) << text;
    EXPECT_EQ(stop, result.ptr) << text;
    EXPECT_EQ(mine, theirs) << text;
  }
  for (const std::string text : {"", " 1", "+1", "-", "x", "1e999"}) {
    double mine = 0;
    EXPECT_EQ(parse_double_with_c_library(text.data(), text.data() + text.size(), mine), nullptr) << text;
  }
}

}  // namespace
