// Where a prototype's finest band goes between its photo and its in-sample synthesis (issue 28, step 2): each
// step of the path measured alone, on luminance, as E(after) / E(before) with E the finest-band energy that
// evaluation reports (mean of (g - G_1 * g)², face_layout.h finest_band_mask). A resampling is measured
// against the same warp through an ideal one (the source upsampled 4x by FFT zero-padding, then resampled:
// at 4x the kernel is flat over the whole original band), so the geometry's own effect (a squint stretched
// open) is left out of the figure and reported beside it.
//
//   finest_band_path SET_DIR [--neutral STEM]
//
// Prints one row per non-neutral prototype and the mean, as JSON lines on stdout.
#include <facesynth/alignment.h>
#include <facesynth/colour.h>
#include <facesynth/face_layout.h>
#include <facesynth/model.h>
#include <facesynth/prototype_set.h>
#include <facesynth/synthesis.h>

#include <cstdio>
#include <iostream>
#include <map>
#include <opencv2/imgproc.hpp>
#include <string>

using namespace facesynth;

namespace {

double finest_energy(const cv::Mat& gray, const cv::Mat& mask) {
  cv::Mat blurred;
  cv::GaussianBlur(gray, blurred, cv::Size(0, 0), 1.0, 1.0, cv::BORDER_REFLECT);
  const cv::Mat band = gray - blurred;
  return cv::mean(band.mul(band), mask)[0];
}

// A single-channel plane upsampled `factor` times by zero-padding its spectrum (band-limited, periodic):
// sample (x, y) of the input sits at (factor x, factor y).
cv::Mat fft_upsampled(const cv::Mat& plane, int factor) {
  cv::Mat spectrum;
  cv::dft(plane, spectrum, cv::DFT_COMPLEX_OUTPUT);
  const int h = plane.rows, w = plane.cols;
  cv::Mat big = cv::Mat::zeros(h * factor, w * factor, CV_32FC2);
  const int hh = (h + 1) / 2, hw = (w + 1) / 2;  // non-negative frequencies (the Nyquist bin of an even side
                                                 // goes with the negative ones: negligible energy)
  const auto copy = [&](int y0, int x0, int rows, int cols, int Y0, int X0) {
    if (rows > 0 && cols > 0) spectrum(cv::Rect(x0, y0, cols, rows)).copyTo(big(cv::Rect(X0, Y0, cols, rows)));
  };
  const int H = h * factor, W = w * factor;
  copy(0, 0, hh, hw, 0, 0);
  copy(0, hw, hh, w - hw, 0, W - (w - hw));
  copy(hh, 0, h - hh, hw, H - (h - hh), 0);
  copy(hh, hw, h - hh, w - hw, H - (h - hh), W - (w - hw));
  cv::Mat out;
  cv::idft(big, out, cv::DFT_REAL_OUTPUT | cv::DFT_SCALE);
  return out * double(factor * factor);
}

// `plane` resampled through `map` the ideal way: 4x FFT upsampling, then OpenCV's Lanczos-4 at 4x (not
// facesynth's remap, whose kernel is what is measured).
cv::Mat ideal_remap(const cv::Mat& plane, const cv::Mat& map) {
  constexpr int kFactor = 4;
  const cv::Mat fine = fft_upsampled(plane, kFactor);
  cv::Mat fine_map = map * double(kFactor), out;
  cv::remap(fine, out, fine_map, cv::noArray(), cv::INTER_LANCZOS4, cv::BORDER_REFLECT_101);
  return out;
}

struct Row {
  std::string name;
  std::map<std::string, double> ratio;
};

void print(const Row& row) {
  std::cout << "{\"name\": \"" << row.name << "\"";
  for (const auto& [key, value] : row.ratio) std::printf(", \"%s\": %.4f", key.c_str(), value), std::fflush(stdout);
  std::cout << "}" << std::endl;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::cerr << "usage: finest_band_path SET_DIR [--neutral STEM]\n";
    return 2;
  }
  try {
    PrototypeSetOptions set_options;
    if (argc >= 4 && std::string(argv[2]) == "--neutral") set_options.neutral = argv[3];
    const PrototypeSet set = load_prototype_set(argv[1], set_options);
    const Prototype& neutral = set.neutral();
    const auto model = std::make_shared<const Model>(analyze(set));
    const Synthesizer synthesizer(model);
    const cv::Size frame = neutral.image.size();
    AlignmentOptions plain = model->options.alignment;
    plain.equalize_colours = false;
    std::vector<Row> rows;
    for (size_t t = 0; t < set.prototypes.size(); ++t) {
      if (t == set.neutral_index) continue;
      const Prototype& p = set.prototypes[t];
      Row row{p.name, {}};
      // The photo in the neutral's frame at its own pixel coordinates, as evaluation compares it.
      const cv::Rect shared = cv::Rect(cv::Point(0, 0), p.image.size()) & cv::Rect(cv::Point(0, 0), frame);
      cv::Mat in_frame;
      cv::copyMakeBorder(p.image(shared), in_frame, 0, frame.height - shared.height, 0, frame.width - shared.width,
                         cv::BORDER_REPLICATE);
      const cv::Mat photo = luminance(in_frame);
      cv::Mat photo_mask = finest_band_mask(p.points, frame);
      photo_mask(cv::Rect(shared.width, 0, frame.width - shared.width, frame.height)).setTo(0);
      photo_mask(cv::Rect(0, shared.height, frame.width, frame.height - shared.height)).setTo(0);
      // Alignment's resampling, colours untouched: Lanczos-4 against the ideal through the same map.
      const AlignmentWarp warp = alignment_warp(p.points, neutral.points, frame, plain);
      const AlignedPrototype aligned_plain = align_to_neutral(p.image, p.points, neutral.image, neutral.points, plain);
      const cv::Mat aligned_mask = finest_band_mask(aligned_plain.points, frame);
      const cv::Mat ideal_aligned = ideal_remap(luminance(p.image), warp.map);
      const double e_ideal_aligned = finest_energy(ideal_aligned, aligned_mask);
      row.ratio["1_alignment_resampling"] =
          finest_energy(luminance(aligned_plain.image), aligned_mask) / e_ideal_aligned;
      row.ratio["1g_alignment_geometry"] = e_ideal_aligned / finest_energy(photo, photo_mask);
      // Colour equalisation (the truth is matched by the same curves, so the ratio scores it as neutral).
      const AlignedPrototype aligned =
          align_to_neutral(p.image, p.points, neutral.image, neutral.points, model->options.alignment);
      const cv::Mat aligned_luma = luminance(aligned.image);
      row.ratio["2_equalisation"] =
          finest_energy(aligned_luma, aligned_mask) / finest_energy(luminance(aligned_plain.image), aligned_mask);
      // 4:2:0 chroma's effect on luminance: the aligned image through the model's colour split and back.
      if (aligned.image.channels() == 3) {
        cv::Mat luma, merged;
        std::vector<cv::Mat> chroma;
        split_luma_chroma(aligned.image, luma, chroma);
        merge_luma_chroma(luma, chroma, merged);
        row.ratio["3_chroma_420"] =
            finest_energy(luminance(merged), aligned_mask) / finest_energy(aligned_luma, aligned_mask);
      }
      // The pyramid in the neutral geometry (float16 layers, picks, blends, restore gain, the collapse), per
      // method, without the post-warp.
      for (const SynthesisMethod method : {SynthesisMethod::multilayer, SynthesisMethod::blendshape}) {
        const std::string tag = method == SynthesisMethod::multilayer ? "ml" : "bs";
        SynthesisOptions options = recommended_synthesis_options(*model);
        options.method = method;
        options.outside = OutsideSource::dominant;
        options.post_warp = false;
        cv::Mat unwarped, warped;
        synthesizer.synthesize(p.points, options, unwarped);
        const cv::Mat unwarped_luma = luminance(unwarped);
        row.ratio["4_pyramid_" + tag] =
            finest_energy(unwarped_luma, aligned_mask) / finest_energy(aligned_luma, aligned_mask);
        options.post_warp = true;
        synthesizer.synthesize(p.points, options, warped);
        // The post-warp's resampling against the ideal one of the same (unwarped) synthesis.
        cv::Mat map;
        post_warp_bands(p.points, model->neutral_points, frame, model->options.alignment).all_rows(map);
        const cv::Mat ideal_warped = ideal_remap(unwarped_luma, map);
        const double e_ideal_warped = finest_energy(ideal_warped, photo_mask);
        row.ratio["5_post_warp_resampling_" + tag] = finest_energy(luminance(warped), photo_mask) / e_ideal_warped;
        row.ratio["5g_post_warp_geometry_" + tag] = e_ideal_warped / finest_energy(unwarped_luma, aligned_mask);
        // The whole path against the photo (with equalisation's curves, as evaluation scores it).
        cv::Mat truth = in_frame.clone();
        apply_tone_curves_on_face(aligned.tone_curves, p.points, truth);
        row.ratio["6_total_" + tag] =
            finest_energy(luminance(warped), photo_mask) / finest_energy(luminance(truth), photo_mask);
      }
      print(row);
      rows.push_back(row);
    }
    Row mean{"mean", {}};
    for (const Row& row : rows)
      for (const auto& [key, value] : row.ratio) mean.ratio[key] += value / double(rows.size());
    print(mean);
  } catch (const std::exception& e) {
    std::cerr << "finest_band_path: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
