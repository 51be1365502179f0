// Channel conversions shared by analysis, evaluation and the tools.
#pragma once

#include <opencv2/core.hpp>
#include <vector>

namespace facesynth {

// Rec. 709 luminance weights of R, G, B.
inline constexpr float kLuminanceWeights[3] = {0.2126f, 0.7152f, 0.0722f};

// Luminance of an H by W by C image (C = 1: itself; C = 3: Rec. 709 weights), CV_32FC1.
cv::Mat luminance(const cv::Mat& image);

// An H by W by C float image as RGB: C = 3 unchanged, C = 1 repeated into three channels.
cv::Mat as_rgb(const cv::Mat& image);

// Luminance and chroma at half resolution (4:2:0), how facesynth keeps colour photos: detail lives on the
// luminance, and colour, which the eye resolves far more coarsely, is kept and resampled at a quarter of
// the pixels. Chroma planes are U = B - Y and V = R - Y (Y: Rec. 709, exact inverse below); chroma pixel
// (i, j) covers image pixels 2i, 2i + 1 by 2j, 2j + 1 (its centre at image coordinates (2i + 0.5, 2j + 0.5)),
// an odd last row or column covering one.
cv::Size chroma_size(cv::Size image_size);  // ⌈W / 2⌉ by ⌈H / 2⌉

// rgb: H by W by 3 CV_32F in; luma: H by W CV_32FC1; chroma: {U, V}, each chroma_size CV_32FC1 (the 2 by 2
// means).
void split_luma_chroma(const cv::Mat& rgb, cv::Mat& luma, std::vector<cv::Mat>& chroma);

// The inverse: rgb H by W by 3 CV_32F from luma (H by W CV_32FC1) and chroma ({U, V}, chroma_size),
// the chroma upsampled by linear interpolation between chroma pixel centres (JPEG's "fancy" upsampling: 3/4
// and 1/4 of the two nearest along each axis; the edge pixels taken as they are). A preallocated rgb of
// that size and type is written in place. Rows in parallel.
void merge_luma_chroma(const cv::Mat& luma, const std::vector<cv::Mat>& chroma, cv::Mat& rgb);

// sRGB's decoding (IEC 61966-2-1): 8 and 16-bit photos hold sRGB-encoded values, renderers (Blender's float
// images among them) take scene-linear light. c / 12.92 up to 0.04045, ((c + 0.055) / 1.055)^2.4 above; a
// negative value decodes as the linear segment, so the curve stays odd-free and monotone outside [0, 1].
float srgb_to_linear(float encoded);

// An H by W by C float image (CV_32F, C = 1 or 3, top row first) into an RGBA float buffer as Blender's
// image pixels hold it: rows bottom to top, alpha 1, grey repeated into R, G and B, and, with `decode_srgb`,
// sRGB-decoded to linear (srgb_to_linear, through a table of 4097 samples interpolated linearly: within
// 2e-7 of the formula over [0, 1]). rgba: 4 W H floats, written in full. Rows in parallel. Why here: the same
// packing done with numpy (a flipped, strided copy) took 16 ms at 1024², a third of a live frame.
void to_bottom_up_rgba(const cv::Mat& image, bool decode_srgb, float* rgba);

}  // namespace facesynth
