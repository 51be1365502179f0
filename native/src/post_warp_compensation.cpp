#include "post_warp_compensation.h"

#include <algorithm>
#include <opencv2/imgproc.hpp>

namespace facesynth::detail {
namespace {

// The largest gain post-warp compensation gives (PostWarpGain::gain's limit): the resampling keeps at least
// 0.6 of any frequency the finest band weighs (lanczos_energy_response), so this is never reached on faces.
constexpr double kPostWarpGainLimit = 2.0;

}  // namespace

// Per prototype, the terms of post-warp compensation (post_warp_gain.h), from a patch of the neutral's face
// (its bounding box, at most 256 by 256 pixels about its centre: the background's smooth spectrum would
// understate the face's loss): the sum of its full-size layers and its finest layer. About 10 ms per prototype.
std::vector<PostWarpGain> post_warp_gains(const Model& m) {
  constexpr int kPatch = 256;
  const cv::Rect face = cv::boundingRect(m.face_mask) & cv::Rect(cv::Point(0, 0), m.image_size);
  const cv::Size size(std::min({kPatch, m.image_size.width, std::max(face.width, 8)}),
                      std::min({kPatch, m.image_size.height, std::max(face.height, 8)}));
  const cv::Point centre = face.area() > 0 ? (face.tl() + face.br()) / 2
                                           : cv::Point(m.image_size.width / 2, m.image_size.height / 2);
  const cv::Rect patch(std::clamp(centre.x - size.width / 2, 0, m.image_size.width - size.width),
                       std::clamp(centre.y - size.height / 2, 0, m.image_size.height - size.height), size.width,
                       size.height);
  std::vector<PostWarpGain> gains;
  for (const ModelPrototype& p : m.prototypes) {
    cv::Mat full = cv::Mat::zeros(size, CV_32F), finest, layer;
    for (int g = 0; g < m.layout.layer_count(); ++g) {
      if (m.layout.layer_size(g) != m.image_size) continue;
      p.layers[size_t(g)](patch).convertTo(layer, CV_32F);
      full += layer;
      if (g == 0) layer.copyTo(finest);
    }
    gains.emplace_back(full, finest);
  }
  return gains;
}

void compensate_post_warp(const Model& m, const BandedWarpMap& map, const std::vector<PostWarpGain>& gains, int stride,
                          CellWeights& finest) {
  const int G = m.grid, W = m.image_size.width, H = m.image_size.height;
  std::vector<PostWarpGain::Terms> sums;  // per pick, in CellWeights' flat order
  std::vector<int> counts(size_t(G * G), 0);
  const Pick* first_pick = finest[0].begin();
  sums.assign(size_t(finest[finest.size() - 1].end() - first_pick), PostWarpGain::Terms{0, 0, 0});
  cv::Mat row;
  for (int y = stride / 2; y < map.size().height; y += stride) {
    map.rows(y, y + 1, row);
    const cv::Vec2f* positions = row.ptr<cv::Vec2f>(0);
    for (int x = stride / 2; x < map.size().width; x += stride) {
      const double sx = positions[x][0], sy = positions[x][1];
      if (!(sx >= 0 && sx <= W - 1 && sy >= 0 && sy <= H - 1)) continue;  // read off the frame: edge fill
      const int k = std::min(G - 1, int((sy + 0.5) * G / H)) * G + std::min(G - 1, int((sx + 0.5) * G / W));
      ++counts[size_t(k)];
      for (const Pick& pick : finest[size_t(k)]) {
        const PostWarpGain::Terms& t = gains[size_t(pick.prototype)].terms(sx, sy);
        PostWarpGain::Terms& sum = sums[size_t(&pick - first_pick)];
        sum.a += t.a, sum.b += t.b, sum.c += t.c;
      }
    }
  }
  for (size_t k = 0; k < finest.size(); ++k) {
    if (counts[k] == 0) continue;
    for (Pick& pick : finest[k]) {
      const PostWarpGain::Terms& sum = sums[size_t(&pick - first_pick)];
      const PostWarpGain::Terms mean{sum.a / counts[k], sum.b / counts[k], sum.c / counts[k]};
      pick.weight *= float(PostWarpGain::gain(mean, kPostWarpGainLimit));
    }
  }
}

}  // namespace facesynth::detail
