// Internal to synthesis (synthesis.h): what one pyramid layer takes in each grid cell — which prototypes and
// with what weights. The steps of synthesis make these (weights_shaping.h, sigma_matched_pick.h), rescale them
// (energy_restoring.h, post_warp_compensation.h) and sum the layers with them (layer_accumulation.h).
#pragma once

#include <algorithm>
#include <cstddef>
#include <vector>

namespace facesynth::detail {

// 0 below 0, 1 above 1, C1 between: the ramp of the maximum-effect switch and of the tiles' cross-fades.
inline double smoothstep(double t) {
  t = std::clamp(t, 0.0, 1.0);
  return t * t * (3 - 2 * t);
}

// One contribution to a cell: prototype index and weight.
struct Pick {
  int prototype;
  float weight;
};

// Per grid cell, the prototypes a layer takes there and their weights: for a picked layer its tiles, for a
// blended one the feathered region weights W_i(k) (times the energy gain when restored). Flat — all cells'
// picks in one array, cell k's at [first[k], first[k + 1]) — so a frame's weights cost a few allocations,
// not one per cell and layer. Cells are appended in order: add() their picks, then close_cell().
class CellWeights {
 public:
  template <typename P>
  struct Range {
    P* first;
    P* last;
    P* begin() const { return first; }
    P* end() const { return last; }
  };
  CellWeights() = default;
  explicit CellWeights(size_t cells) { first_.reserve(cells + 1); }
  void add(int prototype, float weight) { picks_.push_back({prototype, weight}); }
  void close_cell() { first_.push_back(picks_.size()); }
  size_t size() const { return first_.size() - 1; }
  Range<Pick> operator[](size_t k) { return {picks_.data() + first_[k], picks_.data() + first_[k + 1]}; }
  Range<const Pick> operator[](size_t k) const { return {picks_.data() + first_[k], picks_.data() + first_[k + 1]}; }

 private:
  std::vector<size_t> first_{0};
  std::vector<Pick> picks_;
};

}  // namespace facesynth::detail
