#include <facesynth/errors.h>
#include <facesynth/face_tracking.h>
#include <facesynth/image_io.h>
#include <facesynth/prototype_picking.h>
#include <facesynth/prototype_set.h>
#include <facesynth/video_reader.h>

#include <gtest/gtest.h>

#include <set>

#include "test_support.h"

namespace facesynth {
namespace {

const LandmarkDetector& detector() {
  static const LandmarkDetector shared;
  return shared;
}

// cap13_edit2.mp4's first 300 frames, raw fits, every frame equally sharp.
const FaceTrack& clip_track() {
  static const FaceTrack track = [] {
    VideoReader reader(testing::sample_video("cap13_edit2.mp4"));
    FaceTracker tracker(detector(), TrackingOptions().lost_below);
    FaceTrack t{"cap13_edit2.mp4", 25.0, 400, 300, {}};
    cv::Mat rgb;
    double time;
    for (int frame = 0; frame < 300 && reader.read(rgb, time); ++frame)
      t.frames.push_back(tracker.track(rgb, frame, time));
    return t;
  }();
  return track;
}

FrameMeasures even_sharpness(const FaceTrack& track) { return {std::vector<double>(track.frames.size(), 100.0)}; }

TEST(PickPrototypeFrames, TheNeutralFirstThenDistinctFramesUpToTheCount) {
  const std::vector<int> picked = pick_prototype_frames(clip_track(), even_sharpness(clip_track()), {8, {}});
  ASSERT_EQ(picked.size(), 8u);
  EXPECT_EQ(std::set<int>(picked.begin(), picked.end()).size(), 8u);
  PrototypePickOptions given{5, 17};
  const std::vector<int> chosen = pick_prototype_frames(clip_track(), even_sharpness(clip_track()), given);
  EXPECT_EQ(chosen.front(), 17);
  EXPECT_EQ(chosen.size(), 5u);
}

TEST(PickPrototypeFrames, NeverABlurredFrameNorABlink) {
  const FaceTrack& track = clip_track();
  const std::vector<int> first = pick_prototype_frames(track, even_sharpness(track), {6, {}});
  // The first expression picked, made blurred: another frame takes its place.
  FrameMeasures blurred = even_sharpness(track);
  blurred.sharpness[first[1]] = 10.0;
  const std::vector<int> without_blur = pick_prototype_frames(track, blurred, {6, {}});
  EXPECT_EQ(std::count(without_blur.begin(), without_blur.end(), first[1]), 0);
  // The same frame with its eyelids shut halfway (upper lids 37, 38 and 43, 44 onto the lower ones' midway).
  FaceTrack blinking = track;
  Points& eyes = *blinking.frames[first[1]].points;
  for (auto [upper, lower] : {std::pair{37, 41}, {38, 40}, {43, 47}, {44, 46}})
    eyes.row(upper) = 0.5 * (eyes.row(upper) + eyes.row(lower));
  const std::vector<int> without_blink = pick_prototype_frames(blinking, even_sharpness(track), {6, {}});
  EXPECT_EQ(std::count(without_blink.begin(), without_blink.end(), first[1]), 0);
}

TEST(PickPrototypeFrames, AClipOfOneShapeGivesNoExpressionAndSaysWhy) {
  FaceTrack still = clip_track();
  for (TrackedFrame& frame : still.frames) frame.points = still.frames[0].points;
  try {
    pick_prototype_frames(still, even_sharpness(still), {6, {}});
    FAIL() << "a clip of one shape gave prototypes";
  } catch (const InvalidArgument& error) {
    EXPECT_NE(std::string(error.what()).find("near-duplicates of the neutral"), std::string::npos) << error.what();
  }
  EXPECT_THROW(pick_prototype_frames(clip_track(), even_sharpness(clip_track()), {1, {}}), InvalidArgument);
  EXPECT_THROW(pick_prototype_frames(clip_track(), even_sharpness(clip_track()), {6, 5000}), InvalidArgument);
}

TEST(PickPrototypes, WritesAPrototypeSetOfTheDecodedFrames) {
  testing::TemporaryFolder folder;
  const PickedPrototypes picked =
      pick_prototypes(testing::sample_video("cap13_edit2.mp4"), folder.path() / "set", detector(), {5, {}});
  ASSERT_EQ(picked.frames.size(), 5u);
  const PrototypeSet set = load_prototype_set(folder.path() / "set");
  EXPECT_EQ(set.prototypes.size(), 5u);
  EXPECT_EQ(set.neutral().name, picked.neutral);
  // A still is its frame as decoded, to the byte.
  VideoReader reader(testing::sample_video("cap13_edit2.mp4"));
  cv::Mat rgb, pixels;
  double time;
  for (int frame = 0; frame <= picked.frames[1]; ++frame) ASSERT_TRUE(reader.read(rgb, time));
  rgb.convertTo(pixels, CV_32F, 1.0 / 255);
  char name[32];
  std::snprintf(name, sizeof name, "frame_%05d.png", picked.frames[1]);
  EXPECT_EQ(cv::norm(read_image(folder.path() / "set" / name).pixels, pixels, cv::NORM_INF), 0.0);
}

}  // namespace
}  // namespace facesynth
