#include <facesynth/errors.h>
#include <facesynth/file_io.h>
#include <facesynth/prototype_picking.h>
#include <facesynth/prototype_set.h>
#include <facesynth/video_evaluation.h>
#include <facesynth/video_evaluation_report.h>

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "test_support.h"

namespace facesynth {
namespace {

TEST(EvaluateOnVideo, PicksFromTheClipAreFoundAtTheirFramesAndEveryOtherScoredFrameIsScored) {
  testing::TemporaryFolder folder;
  const LandmarkDetector detector;
  const auto clip = testing::sample_video("cap13_edit2.mp4");
  const PickedPrototypes picked = pick_prototypes(clip, folder.path() / "set", detector, {4, {}});
  VideoEvaluationOptions options;
  options.every = 50;
  options.evaluation.analysis.segmentation.grid = 16;
  const VideoEvaluation e = evaluate_on_video(load_prototype_set(folder.path() / "set"), clip, detector, options,
                                              folder.path() / "side_by_side.mp4");
  EXPECT_EQ(e.frame_count, 765);
  // Each prototype is found at its own frame (they are the decoded frames, so nearly no difference).
  std::vector<int> sorted = picked.frames;
  std::sort(sorted.begin(), sorted.end());
  EXPECT_EQ(e.prototype_frames, sorted);
  for (double match : e.prototype_match) EXPECT_LT(match, 0.005);
  // Every 50th frame is scored, lost or left out.
  EXPECT_EQ(int(e.frames.size()) + e.lost + e.left_out, 16);
  for (const ScoredFrame& f : e.frames) {
    EXPECT_EQ(f.frame % 50, 0);
    for (int own : e.prototype_frames) EXPECT_GT(std::abs(f.frame - own), options.margin);
    EXPECT_GT(f.multilayer.ssim, 0.5);
    EXPECT_LT(f.multilayer.ssim, 1.0);
    EXPECT_GT(f.blendshape.ssim, 0.5);
  }
  EXPECT_TRUE(std::filesystem::is_regular_file(folder.path() / "side_by_side.mp4"));
  write_video_evaluation_report(e, folder.path() / "report");
  const auto report = nlohmann::json::parse(read_file(folder.path() / "report" / "report.json", 1 << 24));
  EXPECT_EQ(report["frames"].size(), e.frames.size());
  EXPECT_NEAR(report["mean"]["multilayer"]["ssim"].get<double>(), e.mean_multilayer.ssim, 1e-12);
  EXPECT_TRUE(std::filesystem::is_regular_file(folder.path() / "report" / "report.html"));
}

TEST(EvaluateOnVideo, OptionsOutOfRangeAreRefused) {
  const LandmarkDetector detector;
  VideoEvaluationOptions options;
  options.every = 0;
  EXPECT_THROW(evaluate_on_video({}, "clip.mp4", detector, options), InvalidArgument);
}

}  // namespace
}  // namespace facesynth
