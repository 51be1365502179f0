#include <facesynth/errors.h>
#include <facesynth/face_track.h>
#include <facesynth/file_io.h>

#include <gtest/gtest.h>

#include "test_support.h"

namespace facesynth {
namespace {

FaceTrack small_track() {
  FaceTrack track;
  track.video = "clip \"1\".mp4";
  track.fps = 25.0;
  track.width = 400;
  track.height = 300;
  for (int i = 0; i < 3; ++i) {
    TrackedFrame frame;
    frame.frame = i;
    frame.time = i / 25.0;
    frame.confidence = i == 1 ? 0.0 : 0.9;
    if (i != 1) {
      frame.points = Points(68, 2);
      for (int p = 0; p < 68; ++p) frame.points->row(p) << 100.0 + p + 0.1234 * i, 50.0 + p;
    }
    track.frames.push_back(frame);
  }
  return track;
}

// The message parse_track gives for `text`, which must be refused.
std::string refusal(const std::string& text) {
  try {
    parse_track(text, "TRACK.json");
  } catch (const FileError& error) {
    EXPECT_EQ(std::string(error.what()).rfind("TRACK.json: ", 0), 0u) << error.what();
    return error.what();
  }
  ADD_FAILURE() << "accepted: " << text.substr(0, 200);
  return {};
}

TEST(FaceTrack, WrittenAndReadBackToTheStatedDecimals) {
  testing::TemporaryFolder folder;
  const FaceTrack track = small_track();
  write_track(folder.path() / "TRACK.json", track);
  const FaceTrack back = read_track(folder.path() / "TRACK.json");
  EXPECT_EQ(back.video, track.video);
  EXPECT_EQ(back.fps, 25.0);
  EXPECT_EQ(back.width, 400);
  EXPECT_EQ(back.height, 300);
  ASSERT_EQ(back.frames.size(), 3u);
  EXPECT_FALSE(back.frames[1].points.has_value());
  EXPECT_EQ(back.tracked_count(), 2);
  for (int i : {0, 2}) {
    EXPECT_NEAR(back.frames[i].time, i / 25.0, 1e-6);
    EXPECT_NEAR(back.frames[i].confidence, 0.9, 1e-4);
    EXPECT_LE((*back.frames[i].points - *track.frames[i].points).cwiseAbs().maxCoeff(), 0.0005);
  }
}

TEST(FaceTrack, EveryDamagedFileIsRefusedNamingTheProblem) {
  const std::string good = format_track(small_track());
  EXPECT_NE(refusal(good.substr(0, good.size() / 2)).find("not a TRACK.json"), std::string::npos);  // truncated
  EXPECT_NE(refusal("[1, 2]").find("not a JSON object"), std::string::npos);
  EXPECT_NE(refusal("{}").find("has no \"video\""), std::string::npos);

  auto edited = [&](const std::string& from, const std::string& to) {
    std::string text = good;
    const auto at = text.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    return text.replace(at, from.size(), to);
  };
  EXPECT_NE(refusal(edited("\"ibug68\"", "\"mediapipe\"")).find("not ibug68"), std::string::npos);
  EXPECT_NE(refusal(edited("\"fps\": 25.0", "\"fps\": 0")).find("fps must be in (0, 1000]"), std::string::npos);
  EXPECT_NE(refusal(edited("\"frame\": 2", "\"frame\": 1")).find("numbered upwards"), std::string::npos);
  EXPECT_NE(refusal(edited("\"frame\": 0", "\"frame\": -1")).find("numbered upwards"), std::string::npos);
  EXPECT_NE(refusal(edited("\"confidence\": 0.9000", "\"confidence\": 1.5")).find("confidence must be in [0, 1]"),
            std::string::npos);
  EXPECT_NE(refusal(edited("[100.000, 50.000], ", "")).find("has 67 points; the ibug68 layout has 68"),
            std::string::npos);
  EXPECT_NE(refusal(edited("[100.000, 50.000]", "[100.000, 9000]")).find("far outside the 400 by 300 frame"),
            std::string::npos);
  EXPECT_NE(refusal(edited("[100.000, 50.000]", "[100.000]")).find("point 0 is not [x, y]"), std::string::npos);
  EXPECT_NE(refusal(edited("\"frames\": [", "\"frames\": [],\"x\": [")).find("has no frames"), std::string::npos);
  EXPECT_NE(refusal(edited("\"width\": 400", "\"width\": 400.5")).find("whole numbers"), std::string::npos);
}

TEST(FaceTrack, NothingIsWrittenForAnInvalidTrack) {
  testing::TemporaryFolder folder;
  FaceTrack track = small_track();
  track.frames[2].frame = 0;
  EXPECT_THROW(write_track(folder.path() / "TRACK.json", track), FileError);
  EXPECT_FALSE(std::filesystem::exists(folder.path() / "TRACK.json"));
}

}  // namespace
}  // namespace facesynth
