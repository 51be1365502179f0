#include <facesynth/errors.h>
#include <facesynth/video_reader.h>

#include <gtest/gtest.h>

#include <fstream>

#include "test_support.h"

namespace facesynth {
namespace {

std::string open_failure(const std::filesystem::path& path) {
  try {
    VideoReader reader(path);
  } catch (const FileError& error) {
    EXPECT_EQ(std::string(error.what()).rfind(path.string() + ": ", 0), 0u) << error.what();
    return error.what();
  }
  ADD_FAILURE() << path << " opened";
  return {};
}

TEST(VideoReader, EveryFrameOfARealClipInOrderWithItsTime) {
  VideoReader reader(testing::sample_video("cap13_edit2.mp4"));
  EXPECT_EQ(reader.info().width, 400);
  EXPECT_EQ(reader.info().height, 300);
  EXPECT_DOUBLE_EQ(reader.info().fps, 25.0);
  EXPECT_EQ(reader.info().frame_count_estimate, 765);
  cv::Mat rgb;
  double time = 0.0;
  int frames = 0;
  double mean_red = 0.0, mean_blue = 0.0;
  while (reader.read(rgb, time)) {
    ASSERT_EQ(rgb.type(), CV_8UC3);
    EXPECT_NEAR(time, frames / 25.0, 1e-6) << "frame " << frames;
    const cv::Scalar mean = cv::mean(rgb);
    mean_red += mean[0], mean_blue += mean[2];
    ++frames;
  }
  EXPECT_EQ(frames, 765);
  EXPECT_GT(mean_red, mean_blue);        // skin and a warm room: R before B, so the channels are in RGB order
  EXPECT_FALSE(reader.read(rgb, time));  // and stays at the end
}

TEST(VideoReader, WhatIsNotAVideoIsRefusedNamingTheFile) {
  testing::TemporaryFolder folder;
  EXPECT_NE(open_failure(folder.path() / "missing.mp4").find("no such file"), std::string::npos);
  EXPECT_NE(open_failure(folder.path()).find("is a folder"), std::string::npos);
  const auto text = folder.path() / "notes.mp4";
  std::ofstream(text) << "this is not a video\n";
  EXPECT_NE(open_failure(text).find("not a video FFmpeg can read"), std::string::npos);

  // A sound with no picture: a 0.1 s silent 8 kHz WAV, written here.
  const auto sound = folder.path() / "silence.wav";
  {
    std::ofstream out(sound, std::ios::binary);
    auto u32 = [&](std::uint32_t v) { out.write(reinterpret_cast<const char*>(&v), 4); };
    auto u16 = [&](std::uint16_t v) { out.write(reinterpret_cast<const char*>(&v), 2); };
    const std::uint32_t samples = 800;
    out << "RIFF";
    u32(36 + 2 * samples);
    out << "WAVEfmt ";
    u32(16), u16(1), u16(1), u32(8000), u32(16000), u16(2), u16(16);
    out << "data";
    u32(2 * samples);
    for (std::uint32_t i = 0; i < samples; ++i) u16(0);
  }
  EXPECT_NE(open_failure(sound).find("no video stream"), std::string::npos);
}

TEST(VideoReader, ACutOffClipFailsOrEndsEarlyButNeverCrashes) {
  testing::TemporaryFolder folder;
  const auto source = testing::sample_video("cap13_edit2.mp4");
  const auto cut = folder.path() / "cut.mp4";
  {
    std::ifstream in(source, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::ofstream(cut, std::ios::binary) << bytes.substr(0, bytes.size() * 2 / 5);
  }
  try {
    VideoReader reader(cut);
    cv::Mat rgb;
    double time;
    int frames = 0;
    while (reader.read(rgb, time)) ++frames;
    EXPECT_LT(frames, 765);
  } catch (const FileError& error) {
    EXPECT_EQ(std::string(error.what()).rfind(cut.string() + ": ", 0), 0u) << error.what();
  }
}

}  // namespace
}  // namespace facesynth
