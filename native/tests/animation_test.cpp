#include <facesynth/animation.h>
#include <facesynth/errors.h>

#include <gtest/gtest.h>

#include "sample_model.h"

namespace facesynth {
namespace {

// A track in the small model's image: each frame a prototype's points (cycling), frames 2, 3 and 7 lost,
// and frame 0 too when `lost_first`.
FaceTrack prototype_track(int count, bool lost_first = false) {
  const Model& model = testing::small_model();
  FaceTrack track{"prototypes.mp4", 25.0, model.image_size.width, model.image_size.height, {}};
  for (int f = 0; f < count; ++f) {
    TrackedFrame frame{f, f / 25.0, model.prototypes[f % model.prototypes.size()].points, 0.9};
    if (f == 2 || f == 3 || f == 7 || (lost_first && f == 0)) frame.points.reset(), frame.confidence = 0.0;
    track.frames.push_back(frame);
  }
  return track;
}

const Synthesizer& synthesizer() {
  static const Synthesizer shared(std::make_shared<const Model>(testing::small_model()));
  return shared;
}

TEST(Animation, EveryFrameInOrderAndBitIdenticalToSynthesisingItAlone) {
  const FaceTrack track = prototype_track(10);
  const SynthesisOptions options = recommended_synthesis_options(synthesizer().model());
  std::vector<int> delivered;
  animate(
      synthesizer(), track, options, {},
      [&](int frame, const cv::Mat& image) {
        delivered.push_back(frame);
        // A lost frame holds the last tracked one: frames 2 and 3 show frame 1's points, 7 shows 6's.
        const int shown = frame == 2 || frame == 3 ? 1 : frame == 7 ? 6 : frame;
        cv::Mat alone;
        synthesizer().synthesize(*track.frames[shown].points, options, alone);
        EXPECT_EQ(cv::norm(image, alone, cv::NORM_INF), 0.0) << "frame " << frame;
      },
      {}, 2);
  EXPECT_EQ(delivered, std::vector<int>({0, 1, 2, 3, 4, 5, 6, 7, 8, 9}));
}

TEST(Animation, ARangeAndALostFirstFrameTakeTheNearestTrackedPoints) {
  const FaceTrack track = prototype_track(10, true);
  const std::vector<Points> all = animation_points(track, testing::small_model(), {});
  EXPECT_EQ(all.front(), *track.frames[1].points);  // nothing before it: the first tracked frame
  const std::vector<Points> some = animation_points(track, testing::small_model(), {3, 5});
  ASSERT_EQ(some.size(), 3u);
  EXPECT_EQ(some[0], *track.frames[1].points);  // frame 3 is lost: held from frame 1, before the range
  EXPECT_EQ(some[2], *track.frames[5].points);
}

TEST(Animation, TracksOfAnotherImageAndRangesOutsideTheTrackAreRefused) {
  FaceTrack track = prototype_track(10);
  auto refusal = [&](const FrameRange& range) {
    try {
      animation_points(track, testing::small_model(), range);
    } catch (const InvalidArgument& error) {
      return std::string(error.what());
    }
    return std::string("accepted");
  };
  EXPECT_EQ(refusal({5, 20}), "frames 5:20 are not within the track's frames 0:9");
  EXPECT_EQ(refusal({6, 5}), "frames 6:5: the first is after the last");
  track.width = 400;
  EXPECT_NE(refusal({}).find("retarget the track onto the model first"), std::string::npos);
}

TEST(Animation, ASinkThatThrowsStopsTheWorkersAndTheErrorComesBack) {
  const FaceTrack track = prototype_track(40);
  int delivered = 0;
  EXPECT_THROW(animate(synthesizer(), track, {}, {},
                       [&](int, const cv::Mat&) {
                         if (++delivered == 3) throw FileError("out", "disk full");
                       }),
               FileError);
  EXPECT_EQ(delivered, 3);
}

TEST(Animation, AFolderGetsOnePngPerFrameNamedByItsNumber) {
  testing::TemporaryFolder folder;
  const FaceTrack track = prototype_track(6);
  EXPECT_EQ(animate_to_file(synthesizer(), track, {}, {4, 5}, folder.path() / "frames"), 2);
  EXPECT_TRUE(std::filesystem::exists(folder.path() / "frames" / "frame_00004.png"));
  EXPECT_TRUE(std::filesystem::exists(folder.path() / "frames" / "frame_00005.png"));
  EXPECT_FALSE(std::filesystem::exists(folder.path() / "frames" / "frame_00003.png"));
  EXPECT_THROW(animate_to_file(synthesizer(), track, {}, {}, folder.path() / "frames", folder.path() / "a.mp4"),
               InvalidArgument);
}

}  // namespace
}  // namespace facesynth
