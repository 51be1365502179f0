// What the evaluation reports (evaluation_report.cpp, video_evaluation_report.cpp) write the same way: scores
// as JSON and text escaped for HTML.
#pragma once

#include <facesynth/evaluation.h>

#include <nlohmann/json.hpp>
#include <string>

namespace facesynth {

inline nlohmann::json scores_json(const ImageScores& s) {
  return {{"ssim", s.ssim},
          {"blurred_ssim", s.blurred_ssim},
          {"psnr", s.psnr},
          {"detail_ratio", s.detail_ratio},
          {"equivalent_blur", s.equivalent_blur},
          {"finest_band_ratio", s.finest_band_ratio}};
}

inline std::string html_escaped(const std::string& text) {
  std::string out;
  for (char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&#39;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

}  // namespace facesynth
