// The evaluation on video's report (facesynth evaluate --video, evaluate_video()): presentation above the
// core, which only scores (video_evaluation.h). Part of facesynth_report.
#pragma once

#include <facesynth/video_evaluation.h>

#include <filesystem>

namespace facesynth {

// report.json (every scored frame and the means), report.md (the means, the prototypes' frames) and
// report.html (per-frame curves of SSIM and detail ratio of both methods as inline SVG, the table) into
// `folder` (created if missing).
void write_video_evaluation_report(const VideoEvaluation& evaluation, const std::filesystem::path& folder);

}  // namespace facesynth
