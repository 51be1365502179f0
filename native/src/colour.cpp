#include <facesynth/colour.h>
#include <facesynth/errors.h>

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <vector>

namespace facesynth {

cv::Mat luminance(const cv::Mat& image) {
  if (image.channels() == 1) return image;
  if (image.channels() != 3 || image.depth() != CV_32F)
    throw InvalidArgument("luminance: image must be float32 with 1 or 3 channels");
  cv::Mat y;
  cv::transform(image, y, cv::Matx13f(kLuminanceWeights[0], kLuminanceWeights[1], kLuminanceWeights[2]));
  return y;
}

cv::Mat as_rgb(const cv::Mat& image) {
  if (image.channels() == 3) return image;
  if (image.channels() != 1) throw InvalidArgument("as_rgb: image must have 1 or 3 channels");
  cv::Mat rgb;
  cv::cvtColor(image, rgb, cv::COLOR_GRAY2RGB);
  return rgb;
}

cv::Size chroma_size(cv::Size image_size) { return {(image_size.width + 1) / 2, (image_size.height + 1) / 2}; }

void split_luma_chroma(const cv::Mat& rgb, cv::Mat& luma, std::vector<cv::Mat>& chroma) {
  if (rgb.channels() != 3 || rgb.depth() != CV_32F || rgb.empty())
    throw InvalidArgument("split_luma_chroma: image must be float32 RGB");
  luma = luminance(rgb);
  std::vector<cv::Mat> planes;
  cv::split(rgb, planes);
  const cv::Size half = chroma_size(rgb.size());
  chroma.resize(2);
  for (int k = 0; k < 2; ++k) {
    cv::Mat difference = planes[size_t(k == 0 ? 2 : 0)] - luma;  // U = B - Y, V = R - Y
    // An odd last row or column is repeated, so its chroma pixel is that row's or column's own mean.
    cv::copyMakeBorder(difference, difference, 0, 2 * half.height - rgb.rows, 0, 2 * half.width - rgb.cols,
                       cv::BORDER_REPLICATE);
    cv::resize(difference, chroma[size_t(k)], half, 0, 0, cv::INTER_AREA);  // exact 2 by 2 means
  }
}

namespace {

// Chroma coordinate of image pixel x along an axis: x / 2 - 0.25, clamped to [0, m - 1] (m chroma pixels).
struct ChromaTap {
  int lo, hi;
  float t;
};
ChromaTap chroma_tap(int x, int m) {
  const double u = std::clamp(x / 2.0 - 0.25, 0.0, double(m - 1));
  const int lo = int(std::floor(u));
  return {lo, std::min(lo + 1, m - 1), float(u - lo)};
}

// The same along a row, doubled: out[2k] = c[k - 1] + 3/4 (c[k] - c[k - 1]), out[2k + 1] = c[k] + 1/4 (c[k + 1] - c[k]),
// the ends taken as they are; n = the image width (2m or 2m - 1).
void upsample_row(const float* c, int m, int n, float* out) {
  out[0] = c[0];
  for (int k = 1; k < m; ++k) out[2 * k] = c[k - 1] + 0.75f * (c[k] - c[k - 1]);
  for (int k = 0; k + 1 < m; ++k) out[2 * k + 1] = c[k] + 0.25f * (c[k + 1] - c[k]);
  if (n == 2 * m) out[n - 1] = c[m - 1];
}

}  // namespace

void merge_luma_chroma(const cv::Mat& luma, const std::vector<cv::Mat>& chroma, cv::Mat& rgb) {
  if (luma.type() != CV_32FC1 || luma.empty()) throw InvalidArgument("merge_luma_chroma: luma must be CV_32FC1");
  const cv::Size half = chroma_size(luma.size());
  if (chroma.size() != 2 || chroma[0].type() != CV_32FC1 || chroma[1].type() != CV_32FC1 || chroma[0].size() != half ||
      chroma[1].size() != half)
    throw InvalidArgument("merge_luma_chroma: chroma must be two CV_32FC1 planes of ⌈W/2⌉ by ⌈H/2⌉");
  if (rgb.data == luma.data && !rgb.empty()) throw InvalidArgument("merge_luma_chroma: rgb must not alias luma");
  rgb.create(luma.size(), CV_32FC3);  // kept when already of this size and type
  const int width = luma.cols;
  const float wr = kLuminanceWeights[0], wb = kLuminanceWeights[2], inverse_g = 1.0f / kLuminanceWeights[1];
  cv::parallel_for_(cv::Range(0, luma.rows), [&](const cv::Range& rows) {
    std::vector<float> between(static_cast<size_t>(2 * half.width)), full(static_cast<size_t>(5 * width));
    float *u_half = between.data(), *v_half = u_half + half.width, *u = full.data(), *v = u + width;
    float *red = v + width, *green = red + width, *blue = green + width;
    // The channel rows, then interleaved by OpenCV's SIMD merge (a loop storing every third float does not
    // vectorise).
    const std::vector<cv::Mat> channel_rows{cv::Mat(1, width, CV_32FC1, red), cv::Mat(1, width, CV_32FC1, green),
                                            cv::Mat(1, width, CV_32FC1, blue)};
    for (int y = rows.start; y < rows.end; ++y) {
      // This row's chroma: between the two chroma rows around it, then doubled along the row.
      const ChromaTap r = chroma_tap(y, half.height);
      const float *u0 = chroma[0].ptr<float>(r.lo), *u1 = chroma[0].ptr<float>(r.hi);
      const float *v0 = chroma[1].ptr<float>(r.lo), *v1 = chroma[1].ptr<float>(r.hi);
      for (int i = 0; i < half.width; ++i) {
        u_half[i] = u0[i] + r.t * (u1[i] - u0[i]);
        v_half[i] = v0[i] + r.t * (v1[i] - v0[i]);
      }
      upsample_row(u_half, half.width, width, u);
      upsample_row(v_half, half.width, width, v);
      const float* yrow = luma.ptr<float>(y);
      for (int x = 0; x < width; ++x) {
        red[x] = yrow[x] + v[x], blue[x] = yrow[x] + u[x];
        green[x] = (yrow[x] - wr * red[x] - wb * blue[x]) * inverse_g;
      }
      cv::Mat out_row(1, width, CV_32FC3, rgb.ptr<float>(y));
      cv::merge(channel_rows, out_row);
    }
  });
}

float srgb_to_linear(float encoded) {
  if (encoded <= 0.04045f) return encoded / 12.92f;
  return static_cast<float>(std::pow((double(encoded) + 0.055) / 1.055, 2.4));
}

namespace {

// srgb_to_linear sampled at i / (kSrgbSamples - 1), interpolated linearly between samples.
constexpr int kSrgbSamples = 4097;

const std::vector<float>& srgb_table() {
  static const std::vector<float> table = [] {
    std::vector<float> t(kSrgbSamples + 1);
    for (int i = 0; i < kSrgbSamples; ++i) t[size_t(i)] = srgb_to_linear(float(double(i) / (kSrgbSamples - 1)));
    t[kSrgbSamples] = t[kSrgbSamples - 1];  // read at i + 1 when the value is exactly 1
    return t;
  }();
  return table;
}

inline float decode(const std::vector<float>& table, float c) {
  if (!(c >= 0.0f && c <= 1.0f)) return srgb_to_linear(c);  // outside the table (and NaN) by the formula
  const float position = c * float(kSrgbSamples - 1);
  const int i = static_cast<int>(position);
  const float t = position - float(i);
  return table[size_t(i)] + t * (table[size_t(i) + 1] - table[size_t(i)]);
}

}  // namespace

void to_bottom_up_rgba(const cv::Mat& image, bool decode_srgb, float* rgba) {
  const int channels = image.channels();
  if (image.depth() != CV_32F || (channels != 1 && channels != 3) || image.empty())
    throw InvalidArgument("to_bottom_up_rgba: image must be float32 with 1 or 3 channels");
  const std::vector<float>& table = srgb_table();
  const int width = image.cols, height = image.rows;
  cv::parallel_for_(cv::Range(0, height), [&](const cv::Range& rows) {
    for (int y = rows.start; y < rows.end; ++y) {
      const float* in = image.ptr<float>(y);
      float* out = rgba + size_t(height - 1 - y) * size_t(width) * 4;
      for (int x = 0; x < width; ++x, out += 4, in += channels) {
        for (int c = 0; c < 3; ++c) {
          const float value = in[channels == 3 ? c : 0];
          out[c] = decode_srgb ? decode(table, value) : value;
        }
        out[3] = 1.0f;
      }
    }
  });
}

}  // namespace facesynth
