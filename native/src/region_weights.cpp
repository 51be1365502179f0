#include <facesynth/errors.h>
#include <facesynth/region_weights.h>

#include <Eigen/Dense>
#include <cmath>
#include <string>

namespace facesynth {
namespace {

// Minimiser of ½ wᵀQw − cᵀw on {Σ w = 1} restricted to the support (other entries 0).
Eigen::VectorXd solve_on_support(const Eigen::MatrixXd& Q, const Eigen::VectorXd& c, const std::vector<int>& support) {
  const int s = static_cast<int>(support.size());
  Eigen::MatrixXd kkt = Eigen::MatrixXd::Zero(s + 1, s + 1);
  Eigen::VectorXd rhs(s + 1);
  for (int a = 0; a < s; ++a) {
    for (int b = 0; b < s; ++b) kkt(a, b) = Q(support[a], support[b]);
    kkt(a, s) = kkt(s, a) = 1.0;
    rhs(a) = c(support[a]);
  }
  rhs(s) = 1.0;
  const Eigen::VectorXd solution = kkt.partialPivLu().solve(rhs);
  Eigen::VectorXd w = Eigen::VectorXd::Zero(Q.rows());
  for (int a = 0; a < s; ++a) w(support[a]) = solution(a);
  return w;
}

// The equality multiplier μ for w on its support: mean of (Qw − c) over the support.
double multiplier(const Eigen::VectorXd& gradient, const Eigen::VectorXd& w) {
  double sum = 0;
  int count = 0;
  for (Eigen::Index i = 0; i < w.size(); ++i)
    if (w(i) > 0) sum += gradient(i), ++count;
  return count > 0 ? sum / count : 0.0;
}

}  // namespace

Eigen::VectorXd simplex_qp(const Eigen::MatrixXd& Q, const Eigen::VectorXd& c) {
  const Eigen::Index m = c.size();
  if (m < 1 || Q.rows() != m || Q.cols() != m) throw InvalidArgument("simplex_qp: Q must be m by m and c of size m");
  if (!Q.allFinite() || !c.allFinite()) throw InvalidArgument("simplex_qp: non-finite input");
  // Start at the best vertex.
  Eigen::Index best = 0;
  for (Eigen::Index i = 1; i < m; ++i)
    if (0.5 * Q(i, i) - c(i) < 0.5 * Q(best, best) - c(best)) best = i;
  Eigen::VectorXd w = Eigen::VectorXd::Zero(m);
  w(best) = 1.0;
  std::vector<int> support{int(best)};
  const double scale = std::max(1.0, Q.cwiseAbs().maxCoeff() + c.cwiseAbs().maxCoeff());
  for (int iteration = 0; iteration < 100 * int(m) + 100; ++iteration) {
    const Eigen::VectorXd target = solve_on_support(Q, c, support);
    // Blocking step: move from w toward the support optimum until an entry would turn negative.
    double step = 1.0;
    int blocking = -1;
    for (int i : support)
      if (target(i) < 0) {
        const double limit = w(i) / (w(i) - target(i));
        if (limit < step) step = limit, blocking = i;
      }
    w += step * (target - w);
    if (blocking >= 0) {
      w(blocking) = 0.0;
      support.erase(std::find(support.begin(), support.end(), blocking));
      continue;
    }
    // At the support optimum: add the index whose multiplier is most negative, if any.
    const Eigen::VectorXd gradient = Q * w - c;
    const double mu = multiplier(gradient, w);
    Eigen::Index entering = -1;
    double most_negative = -1e-12 * scale;
    for (Eigen::Index i = 0; i < m; ++i) {
      if (std::find(support.begin(), support.end(), int(i)) != support.end()) continue;
      if (gradient(i) - mu < most_negative) most_negative = gradient(i) - mu, entering = i;
    }
    if (entering < 0) break;
    support.push_back(int(entering));
  }
  w = w.cwiseMax(0.0);
  return w / w.sum();
}

double simplex_qp_kkt_violation(const Eigen::MatrixXd& Q, const Eigen::VectorXd& c, const Eigen::VectorXd& w) {
  const Eigen::VectorXd gradient = Q * w - c;
  const double mu = multiplier(gradient, w);
  double violation = std::abs(w.sum() - 1.0) + std::max(0.0, -w.minCoeff());
  for (Eigen::Index i = 0; i < w.size(); ++i)
    violation = std::max(violation, w(i) > 0 ? std::abs(gradient(i) - mu) : std::max(0.0, mu - gradient(i)));
  return violation;
}

Eigen::MatrixXd region_weights(const Eigen::MatrixXd& new_points, const std::vector<Eigen::MatrixXd>& prototype_points,
                               const std::vector<std::vector<int>>& region_points, const RegionWeightOptions& options) {
  const Eigen::Index m = static_cast<Eigen::Index>(prototype_points.size());
  if (m < 1) throw InvalidArgument("region weights: no prototypes");
  check_finite(new_points, "feature points");
  if (options.anchor >= m) throw InvalidArgument("region weights: the anchor prototype is out of range");
  const Eigen::Index D = new_points.cols();
  for (const Eigen::MatrixXd& p : prototype_points)
    if (p.rows() != new_points.rows() || p.cols() != D)
      throw InvalidArgument("region weights: " + std::to_string(new_points.rows()) + " by " + std::to_string(D) +
                            " points given, the model has " + std::to_string(p.rows()) + " by " + std::to_string(p.cols()));
  Eigen::MatrixXd weights(static_cast<Eigen::Index>(region_points.size()), m);
  for (size_t r = 0; r < region_points.size(); ++r) {
    const auto& indices = region_points[r];
    const Eigen::Index rows = D * static_cast<Eigen::Index>(indices.size());
    Eigen::MatrixXd A(rows, m);
    Eigen::VectorXd b(rows);
    for (size_t k = 0; k < indices.size(); ++k) {
      const int p = indices[k];
      if (p < 0 || p >= new_points.rows()) throw InvalidArgument("region weights: point index out of range");
      for (Eigen::Index d = 0; d < D; ++d) {
        b(D * Eigen::Index(k) + d) = new_points(p, d);
        for (Eigen::Index i = 0; i < m; ++i) A(D * Eigen::Index(k) + d, i) = prototype_points[size_t(i)](p, d);
      }
    }
    // On the simplex ‖b − Aw‖² = ‖(b − ā) − (A − ā1ᵀ)w‖² (ā the mean prototype): centring changes nothing
    // but puts λ on the scale of how the prototypes differ, not of where the face is in the image.
    const Eigen::VectorXd mean = A.rowwise().mean();
    A.colwise() -= mean;
    b -= mean;
    // ‖b − Aw‖² + λ‖w − e_a‖² = wᵀ(AᵀA + λI)w − 2 (bᵀA + λ e_aᵀ) w + const.
    Eigen::MatrixXd Q = A.transpose() * A;
    const double lambda = options.ridge * std::max(Q.trace() / double(m), 1e-12);
    Q.diagonal().array() += lambda;
    Eigen::VectorXd c = A.transpose() * b;
    if (options.anchor >= 0) c(options.anchor) += lambda;
    weights.row(Eigen::Index(r)) = simplex_qp(2 * Q, 2 * c).transpose();
  }
  return weights;
}

Eigen::MatrixXd region_weights(const Points& new_points, const std::vector<Points>& prototype_points,
                               const std::vector<std::vector<int>>& region_points, const RegionWeightOptions& options) {
  return region_weights(Eigen::MatrixXd(new_points),
                        std::vector<Eigen::MatrixXd>(prototype_points.begin(), prototype_points.end()), region_points,
                        options);
}

}  // namespace facesynth
