#include <facesynth/alignment.h>
#include <facesynth/errors.h>
#include <facesynth/evaluation.h>
#include <facesynth/face_layout.h>

#include <cmath>
#include <opencv2/imgproc.hpp>

namespace facesynth {
namespace {

cv::Mat blurred(const cv::Mat& image, double sigma) {
  if (sigma <= 0) return image.clone();
  cv::Mat out;
  cv::GaussianBlur(image, out, cv::Size(0, 0), sigma, sigma, cv::BORDER_REFLECT);
  return out;
}

double masked_mean(const cv::Mat& values, const cv::Mat& mask) { return cv::mean(values, mask)[0]; }

double ssim(const cv::Mat& a, const cv::Mat& b, const cv::Mat& mask, double data_range) {
  const double c1 = std::pow(0.01 * data_range, 2), c2 = std::pow(0.03 * data_range, 2);
  const cv::Mat mu_a = blurred(a, 1.5), mu_b = blurred(b, 1.5);
  const cv::Mat var_a = blurred(a.mul(a), 1.5) - mu_a.mul(mu_a);
  const cv::Mat var_b = blurred(b.mul(b), 1.5) - mu_b.mul(mu_b);
  const cv::Mat cov = blurred(a.mul(b), 1.5) - mu_a.mul(mu_b);
  cv::Mat numerator = (2 * mu_a.mul(mu_b) + c1).mul(2 * cov + c2);
  cv::Mat denominator = (mu_a.mul(mu_a) + mu_b.mul(mu_b) + c1).mul(var_a + var_b + c2);
  cv::Mat map;
  cv::divide(numerator, denominator, map);
  return masked_mean(map, mask);
}

double detail_energy(const cv::Mat& gray, const cv::Mat& mask) {
  const cv::Mat band = blurred(gray, 0.5) - blurred(gray, 2.0);
  return masked_mean(band.mul(band), mask);
}

}  // namespace

ImageScores score_image(const cv::Mat& image, const cv::Mat& truth, const cv::Mat& mask, double data_range,
                        const cv::Mat& finest_mask) {
  if (image.size() != truth.size() || image.type() != truth.type() || mask.size() != image.size())
    throw InvalidArgument("score_image: image, truth and mask must have one size and type");
  if (cv::countNonZero(mask) == 0) throw InvalidArgument("score_image: empty mask");
  if (!(data_range > 0)) throw InvalidArgument("score_image: data_range must be > 0");
  if (!finest_mask.empty() && (finest_mask.size() != mask.size() || finest_mask.type() != CV_8UC1))
    throw InvalidArgument("score_image: the finest-band mask must be CV_8U of the image's size");
  const cv::Mat a = luminance(image), b = luminance(truth);
  ImageScores s;
  s.ssim = ssim(a, b, mask, data_range);
  s.blurred_ssim = ssim(blurred(a, 1.5), blurred(b, 1.5), mask, data_range);
  cv::Mat difference = a - b;
  s.psnr = 10 * std::log10(data_range * data_range / std::max(masked_mean(difference.mul(difference), mask), 1e-12));
  const double truth_energy = std::max(detail_energy(b, mask), 1e-20), energy = detail_energy(a, mask);
  s.detail_ratio = energy / truth_energy;
  if (s.detail_ratio < 1) {
    double low = 0, high = 8;  // bisection: energy of the blurred truth falls monotonically with σ
    for (int i = 0; i < 30; ++i) {
      const double mid = 0.5 * (low + high);
      (detail_energy(blurred(b, mid), mask) > energy ? low : high) = mid;
    }
    s.equivalent_blur = 0.5 * (low + high);
  }
  cv::Mat finest;  // a new buffer: `mask` is the caller's, read only
  if (!finest_mask.empty()) cv::bitwise_and(mask, finest_mask, finest);
  if (finest.empty() || cv::countNonZero(finest) == 0) finest = mask;
  const auto finest_energy = [&](const cv::Mat& gray) {
    const cv::Mat band = gray - blurred(gray, 1.0);
    return masked_mean(band.mul(band), finest);
  };
  s.finest_band_ratio = finest_energy(a) / std::max(finest_energy(b), 1e-20);
  return s;
}

namespace {

// `held` synthesised at its own points by both methods and scored against itself.
HeldOutResult score_prototype(const Prototype& held, const Prototype& neutral, const Synthesizer& synthesizer,
                              const EvaluationOptions& options) {
  HeldOutResult result;
  result.name = held.name;
  // The output has the neutral's size. A held-out photo of another size is compared in that frame at its own
  // pixel coordinates (cropped or padded, the padding left out of the mask) when its points lie in it: resized
  // to the frame instead, its face was squeezed (stock-emotions-a: 1024 wide onto the neutral's 954), its
  // points no longer its own — so not even in sample did it come back — and its finest band was blurred by the
  // resize (in-sample finest-band ratio 1.15 where the synthesis had in fact lost 10 %). Points outside the
  // frame leave the resize as the only comparison.
  const cv::Size frame = neutral.image.size();
  const bool own_coordinates = (held.points.col(0).array() >= 0).all() && (held.points.col(1).array() >= 0).all() &&
                               (held.points.col(0).array() < frame.width).all() &&
                               (held.points.col(1).array() < frame.height).all();
  cv::Mat valid(frame, CV_8U, cv::Scalar(255));
  if (held.image.size() == frame) {
    held.image.copyTo(result.truth);
  } else if (own_coordinates) {
    const cv::Rect shared = cv::Rect(cv::Point(0, 0), held.image.size()) & cv::Rect(cv::Point(0, 0), frame);
    cv::copyMakeBorder(held.image(shared), result.truth, 0, frame.height - shared.height, 0,
                       frame.width - shared.width, cv::BORDER_REPLICATE);
    valid.setTo(0);
    valid(shared).setTo(255);
  } else {
    cv::resize(held.image, result.truth, frame, 0, 0, cv::INTER_AREA);
  }
  const Points scaled = own_coordinates ? held.points
                                        : Points(held.points.array().rowwise() *
                                                 Eigen::Array<double, 1, 2>(double(frame.width) / held.image.cols,
                                                                            double(frame.height) / held.image.rows));
  result.mask = face_mask(scaled, frame);
  result.mask &= valid;
  // The truth's colours through the tone curves alignment gives this photo (align_to_neutral's, fitted on it
  // in the neutral geometry; on its face, as alignment applies them), so that a model reproducing it exactly
  // scores 1 (a curve fitted on the photo in its own geometry, over its own skin, is another curve: in-sample
  // detail ratios moved by up to 0.03 with it); with equalisation off they are identities. Float maps
  // (displacements) are measurements, kept as they are by the analysis too, and scored on their own scale:
  // SSIM's constants and PSNR's peak take the truth's range inside the face, not 1.
  const bool measurements = result.measurements = held.source_depth == CV_32F;
  double data_range = 1.0;
  if (measurements) {
    double low = 0, high = 0;
    cv::minMaxLoc(luminance(result.truth), &low, &high, nullptr, nullptr, result.mask);
    data_range = std::max(high - low, 1e-12);
  } else if (options.analysis.alignment.equalize_colours) {
    apply_tone_curves_on_face(
        align_to_neutral(held.image, held.points, neutral.image, neutral.points, options.analysis.alignment)
            .tone_curves,
        scaled, result.truth);
  }
  SynthesisOptions multilayer = options.synthesis, blendshape = options.synthesis;
  multilayer.method = SynthesisMethod::multilayer;
  blendshape.method = SynthesisMethod::blendshape;
  synthesizer.synthesize(scaled, multilayer, result.multilayer_image);
  synthesizer.synthesize(scaled, blendshape, result.blendshape_image);
  const cv::Mat finest = finest_band_mask(scaled, frame);
  result.multilayer = score_image(result.multilayer_image, result.truth, result.mask, data_range, finest);
  result.blendshape = score_image(result.blendshape_image, result.truth, result.mask, data_range, finest);
  const int band = synthesizer.neutral_band_pixels(options.synthesis);
  if (band > 0)
    cv::erode(result.mask, result.inside_mask,
              cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * band + 1, 2 * band + 1)));
  else result.inside_mask = result.mask;  // read only from here on
  if (cv::countNonZero(result.inside_mask) > 0) {
    result.multilayer_inside =
        score_image(result.multilayer_image, result.truth, result.inside_mask, data_range, finest);
    result.blendshape_inside =
        score_image(result.blendshape_image, result.truth, result.inside_mask, data_range, finest);
  }
  return result;
}

}  // namespace

ImageScores mean_scores(const std::vector<ImageScores>& scores) {
  ImageScores mean;
  for (const ImageScores& s : scores) {
    mean.ssim += s.ssim, mean.blurred_ssim += s.blurred_ssim, mean.psnr += s.psnr;
    mean.detail_ratio += s.detail_ratio, mean.equivalent_blur += s.equivalent_blur;
    mean.finest_band_ratio += s.finest_band_ratio;
  }
  const double n = std::max<double>(scores.size(), 1);
  mean.ssim /= n, mean.blurred_ssim /= n, mean.psnr /= n, mean.detail_ratio /= n, mean.equivalent_blur /= n,
      mean.finest_band_ratio /= n;
  return mean;
}

namespace {

void require_three(const PrototypeSet& set, const char* what) {
  if (set.prototypes.size() < 3)
    throw InvalidArgument(std::string("evaluation: ") + what + " needs at least 3 prototypes, got " +
                          std::to_string(set.prototypes.size()));
}

}  // namespace

std::vector<HeldOutResult> evaluate_leave_one_out(const PrototypeSet& set, const EvaluationOptions& options,
                                                  const ProgressCallback& progress) {
  require_three(set, "leave-one-out");
  std::vector<HeldOutResult> results;
  const size_t folds = set.prototypes.size() - 1;
  for (size_t t = 0, fold = 0; t < set.prototypes.size(); ++t) {
    if (t == set.neutral_index) continue;
    const Prototype& held = set.prototypes[t];
    if (progress) progress(double(fold) / double(folds), "leave out " + held.name);
    PrototypeSet rest = set;
    rest.prototypes.erase(rest.prototypes.begin() + long(t));
    if (rest.neutral_index > t) --rest.neutral_index;
    const auto model = std::make_shared<const Model>(analyze(rest, options.analysis));
    const Synthesizer synthesizer(model);
    results.push_back(score_prototype(held, set.neutral(), synthesizer, options));
    ++fold;
  }
  if (progress) progress(1.0, "done");
  return results;
}

std::vector<HeldOutResult> evaluate_in_sample(const PrototypeSet& set, const EvaluationOptions& options,
                                              const ProgressCallback& progress) {
  require_three(set, "the in-sample evaluation");
  if (progress) progress(0.0, "analyse the whole set");
  const auto model = std::make_shared<const Model>(analyze(set, options.analysis));
  const Synthesizer synthesizer(model);
  std::vector<HeldOutResult> results;
  for (size_t t = 0; t < set.prototypes.size(); ++t) {
    if (t == set.neutral_index) continue;
    if (progress)
      progress(0.5 + 0.5 * double(results.size()) / double(set.prototypes.size() - 1),
               "synthesise " + set.prototypes[t].name);
    results.push_back(score_prototype(set.prototypes[t], set.neutral(), synthesizer, options));
  }
  if (progress) progress(1.0, "done");
  return results;
}

}  // namespace facesynth
