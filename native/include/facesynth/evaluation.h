// Leave-one-out evaluation (paper §5's cross-validation, made objective; the reports: evaluation_report.h): every non-neutral prototype is held
// out, a model is analysed from the others, and the held-out photo is synthesised at its own points by both
// methods and compared with it.
//
// Figures, all on luminance (Rec. 709) inside the held-out face's mask (face_layout.h, its own points):
//   SSIM          Wang et al. 2004, Gaussian window σ 1.5, K1 = 0.01, K2 = 0.03, dynamic range 1
//   blurred SSIM  the same after blurring both images with a Gaussian of σ 1.5: shape and shading without
//                 the fine detail, which plain SSIM punishes when present but not pixel-aligned
//   PSNR          10 log10(1 / MSE)
//   detail ratio  energy of the difference-of-Gaussians band (σ 0.5 minus σ 2) of the synthesis over the
//                 truth's: 1 = as much fine detail as the truth
//   equivalent blur  the Gaussian σ whose blurring of the truth loses as much of that band's energy as the
//                 synthesis has lost (0 when it lost none): the objective twin of the paper's detail scale
// The truth's colours are first mapped through the tone curve alignment gives that photo (fitted on it
// aligned to the neutral, on the neutral's skin: alignment.h fit_tone_curves), so colour equalisation is not
// scored as an error; with equalisation off, the truth keeps its colours. A photo of another size than the
// neutral's is compared in the neutral's frame at its own pixel coordinates (cropped or padded, the padding
// left out of the mask); only when its points fall outside that frame is it resized onto it.
#pragma once

#include <facesynth/model.h>
#include <facesynth/progress.h>
#include <facesynth/synthesis.h>

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace facesynth {

struct ImageScores {
  double ssim = 0, blurred_ssim = 0, psnr = 0, detail_ratio = 0, equivalent_blur = 0;
  // The finest band alone: E(image) / E(truth), E = mean of (g - G_1 * g)² (g the luminance, G_1 a Gaussian
  // of σ 1 px) over the scored mask within the finest-band mask (face_layout.h finest_band_mask); 1 = the
  // truth's finest detail, below 1 lost, above 1 invented.
  double finest_band_ratio = 0;
};

// Scores of `image` against `truth` (both H by W by C, CV_32F, same size) inside `mask` (CV_8U), on
// luminance. data_range: the L of SSIM's constants (0.01 L)², (0.03 L)² and PSNR's peak — 1 for images
// scaled to [0, 1]; leave-one-out passes the truth's range inside the mask for float maps (displacements).
// finest_mask (CV_8U, the size; empty: `mask` alone): where within `mask` the finest band is measured
// (finest_band_mask of the truth's points); an intersection with no pixel measures over `mask`.
ImageScores score_image(const cv::Mat& image, const cv::Mat& truth, const cv::Mat& mask, double data_range = 1.0,
                        const cv::Mat& finest_mask = cv::Mat());

// Each figure's mean over `scores` (all zero for none).
ImageScores mean_scores(const std::vector<ImageScores>& scores);

struct HeldOutResult {
  std::string name;
  ImageScores multilayer, blendshape;
  // The same inside the face, away from the band where the outside's source (the neutral by default) shows
  // through (Synthesizer::neutral_band_pixels: the mask eroded by it); unset when nothing is left of the mask.
  std::optional<ImageScores> multilayer_inside, blendshape_inside;
  cv::Mat truth, multilayer_image, blendshape_image;  // H by W by C, CV_32F (truth colour-matched)
  cv::Mat mask;                                       // H by W CV_8U: the held-out face
  cv::Mat inside_mask;                                // H by W CV_8U: mask eroded by that band
  bool measurements = false;                          // float maps (displacements): not colour-matched
};

struct EvaluationOptions {
  AnalysisOptions analysis;
  SynthesisOptions synthesis;  // method: both are scored whatever it says
};

// Leave-one-out over a loaded set. Needs at least 3 prototypes (2 remain for each model).
std::vector<HeldOutResult> evaluate_leave_one_out(const PrototypeSet& set, const EvaluationOptions& options = {},
                                                  const ProgressCallback& progress = {});

// In sample: one model of the whole set, each non-neutral prototype synthesised at its own points and scored
// against itself (the same figures) — what a model reproduces; ideally itself. Needs
// at least 3 prototypes. write_evaluation_report(..., in_sample = true) titles the report so.
std::vector<HeldOutResult> evaluate_in_sample(const PrototypeSet& set, const EvaluationOptions& options = {},
                                              const ProgressCallback& progress = {});

}  // namespace facesynth
