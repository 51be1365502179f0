// Internal: groups of points joined transitively (union-find), for the warp map's close centres and
// alignment's merged point pairs.
#pragma once

#include <Eigen/Core>
#include <vector>

namespace facesynth::detail {

// The groups of n points that `linked(i, j)` (i < j) joins, transitively (union-find): for each point the
// index of its group's representative, equal for all members.
template <typename Linked>
std::vector<Eigen::Index> transitive_groups(Eigen::Index n, Linked linked) {
  std::vector<Eigen::Index> parent(static_cast<size_t>(n));
  for (Eigen::Index i = 0; i < n; ++i) parent[size_t(i)] = i;
  const auto root = [&](Eigen::Index i) {
    while (parent[size_t(i)] != i) i = parent[size_t(i)] = parent[size_t(parent[size_t(i)])];
    return i;
  };
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = i + 1; j < n; ++j)
      if (linked(i, j)) parent[size_t(root(j))] = root(i);
  for (Eigen::Index i = 0; i < n; ++i) parent[size_t(i)] = root(i);
  return parent;
}

}  // namespace facesynth::detail
