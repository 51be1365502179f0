// Internal: real-to-complex 2-D FFTs through FFTW (single precision), with plans cached per size.
// FFTW's planner is not thread-safe, so planning is serialised; executing a plan on new arrays is thread-safe.
#pragma once

#include <complex>
#include <opencv2/core.hpp>

namespace facesynth::detail {

using Complex = std::complex<float>;

// Half spectrum of an H by W real image: H rows of W / 2 + 1 complex bins (FFTW's r2c layout).
inline cv::Size half_spectrum_size(cv::Size image) { return {image.width / 2 + 1, image.height}; }

// spectrum = unnormalised DFT(image): H by (W/2 + 1), CV_32FC2. (Callers fold the 1 / (H W) into the masks
// they apply next, saving a pass.)
void forward_fft(const cv::Mat& image, cv::Mat& spectrum);

// image = unnormalised inverse DFT of a Hermitian half spectrum (CV_32FC2, H by W/2+1) into H by W CV_32F.
// `spectrum` is used as scratch and destroyed.
void inverse_fft(cv::Mat& spectrum, cv::Size image_size, cv::Mat& image);

}  // namespace facesynth::detail
