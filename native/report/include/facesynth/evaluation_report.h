// The leave-one-out and in-sample evaluations' report (facesynth evaluate): presentation above the core, which
// only scores (evaluation.h). Built as facesynth_report, which the CLI and the Python module link.
#pragma once

#include <facesynth/evaluation.h>

#include <filesystem>
#include <vector>

namespace facesynth {

// Writes report.json, report.md, <stem>.png montages (truth | blend shape | multi-layer | detail crops),
// figures.png (per-prototype and mean detail ratio and SSIM of both methods: y axes with ticks, each bar's
// value, full names, a legend) and report.html (the table with the better value of each pair shaded, the
// figures and every montage, as local files beside it: a browser opens it with no network) into `folder`
// (created if missing). report.json and report.md give every figure twice: over the whole face mask and
// inside it (HeldOutResult's inside scores).
void write_evaluation_report(const std::vector<HeldOutResult>& results, const std::filesystem::path& folder,
                             bool in_sample = false);

}  // namespace facesynth
