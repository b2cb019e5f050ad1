// Residual structure: white noise, time-correlated and repeatable parts. The maths is in
// docs/bound.md ("Structured residual").
#include "residual_structure.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include "gram_sum.h"
#include "magcal/coverage.h"
#include "robust_statistics.h"
#include "uncertainty.h"

namespace magcal::internal {
namespace {

// Second differences e = d[i+1] - 2 d[i] + d[i-1] of white noise have variance 6 sigma^2.
constexpr double kSecondDifferenceVariance = 6.0;
// Relative standard error of a MAD-based sigma from n values, times sqrt(n): the MAD has
// 37 % of the sample standard deviation's efficiency, so Var(sigma_hat) = 1.35 sigma^2 /
// n. Second differences are correlated over 3 samples; counting them as n / 2 independent
// values makes the test conservative.
constexpr double kMadRelativeError = 1.16;
// Samples per matrix product of the information sums (3 x 9 x 256 doubles on the stack).
constexpr int kInformationChunk = 256;

// The 5 real degree-2 harmonics u'B_k u, normalised to unit mean square over the sphere:
// B_k traceless symmetric and orthogonal, with E_u[(u'Bu)^2] = 2 tr(B^2) / 15 = 1.
std::array<Eigen::Matrix3d, 5> degree_two_basis() {
  std::array<Eigen::Matrix3d, 5> basis;
  basis[0] << 1, 0, 0, 0, -1, 0, 0, 0, 0;
  basis[1] << 1, 0, 0, 0, 1, 0, 0, 0, -2;
  basis[2] << 0, 1, 0, 1, 0, 0, 0, 0, 0;
  basis[3] << 0, 0, 1, 0, 0, 0, 1, 0, 0;
  basis[4] << 0, 0, 0, 0, 0, 1, 0, 1, 0;
  for (Eigen::Matrix3d& b : basis) b *= std::sqrt(7.5 / (b * b).trace());
  return basis;
}

// The per-sample row g = d(signed distance)/d(theta) at a closest point.
Vector9d distance_row(const Eigen::Matrix3d& shape_inverse, const Eigen::Vector3d& u,
                      double distance) {
  ClosestPoint point;
  point.direction = u;
  point.normal = (shape_inverse * u).normalized();
  point.signed_distance = distance;
  Vector9d row;
  distance_jacobian(Model::kSymmetric, point, row.data());
  return row;
}

// Robust white-noise sigma from second differences of the inliers' distances, in the
// order logged; and how many differences it used.
double second_difference_sigma(const Eigen::VectorXd& d, const Eigen::VectorXd& w,
                               std::int64_t* used) {
  std::vector<double> differences;
  differences.reserve(static_cast<std::size_t>(d.size()));
  for (Eigen::Index i = 1; i + 1 < d.size(); ++i) {
    if (w(i - 1) > 0.0 && w(i) > 0.0 && w(i + 1) > 0.0) {
      differences.push_back(std::abs(d(i + 1) - 2.0 * d(i) + d(i - 1)));
    }
  }
  *used = static_cast<std::int64_t>(differences.size());
  if (differences.empty()) return 0.0;
  return kMadToSigma * median_in_place(&differences) /
         std::sqrt(kSecondDifferenceVariance);
}

// The residual's correlation time, in samples: the first lag at which its
// autocorrelation falls below 1/e (doubling, then bisection; at least 1). Inliers only,
// outliers read as 0. O(N log lag).
std::int64_t correlation_lag(const Eigen::VectorXd& relative, const Eigen::VectorXd& w) {
  const Eigen::Index n = relative.size();
  Eigen::VectorXd r = Eigen::VectorXd::Zero(n);
  double mean = 0.0, count = 0.0;
  for (Eigen::Index i = 0; i < n; ++i) {
    if (w(i) > 0.0) {
      mean += relative(i);
      count += 1.0;
    }
  }
  if (count < 2.0) return 1;
  mean /= count;
  for (Eigen::Index i = 0; i < n; ++i) r(i) = w(i) > 0.0 ? relative(i) - mean : 0.0;
  const double variance = r.squaredNorm() / count;
  if (!(variance > 0.0)) return 1;
  auto correlation = [&](Eigen::Index lag) {
    const double sum = r.head(n - lag).dot(r.tail(n - lag));
    return sum /
           (static_cast<double>(n - lag) * variance * count / static_cast<double>(n));
  };
  const double threshold = std::exp(-1.0);
  Eigen::Index lag = 1;
  while (lag < n / 4 && correlation(lag) > threshold) lag *= 2;
  Eigen::Index low = lag / 2, high = lag;  // correlation(low) > threshold >= at high
  while (high - low > 1) {
    const Eigen::Index middle = (low + high) / 2;
    (correlation(middle) > threshold ? low : high) = middle;
  }
  return std::max<std::int64_t>(1, high);
}

// The repeatable directional variance: per direction cell visited at least twice (visits
// separated by more than `gap` samples), the mean product of the visits' mean relative
// residuals over distinct pairs, which is zero in expectation when the residual does not
// repeat with direction. Averaged over the cells; significant when the mean exceeds
// `significance` standard errors.
void repeatable_variance(const Eigen::VectorXd& relative, const Eigen::Matrix3Xd& u,
                         const Eigen::VectorXd& w, int cells, std::int64_t gap,
                         double significance, int min_cells, ResidualStructure* out) {
  const Eigen::Index n = relative.size();
  double weight_sum = 0.0, mean = 0.0;
  for (Eigen::Index i = 0; i < n; ++i) {
    if (w(i) > 0.0) {
      mean += relative(i);
      weight_sum += 1.0;
    }
  }
  if (!(weight_sum > 0.0)) return;
  mean /= weight_sum;
  struct Visit {
    double sum = 0.0;
    double count = 0.0;
  };
  std::vector<std::vector<Visit>> visits(static_cast<std::size_t>(cells));
  std::vector<Eigen::Index> last(static_cast<std::size_t>(cells), -1);
  for (Eigen::Index i = 0; i < n; ++i) {
    if (!(w(i) > 0.0) || !(u.col(i).squaredNorm() > 0.0)) continue;
    const auto c = static_cast<std::size_t>(coverage_cell(u.col(i), cells));
    if (visits[c].empty() || i - last[c] > gap) visits[c].emplace_back();
    visits[c].back().sum += relative(i) - mean;
    visits[c].back().count += 1.0;
    last[c] = i;
  }
  std::vector<double> per_cell;
  for (const std::vector<Visit>& cell : visits) {
    if (cell.size() < 2) continue;
    double sum = 0.0, sum_squares = 0.0;
    for (const Visit& visit : cell) {
      const double m = visit.sum / visit.count;
      sum += m;
      sum_squares += m * m;
    }
    const double k = static_cast<double>(cell.size());
    per_cell.push_back((sum * sum - sum_squares) / (k * (k - 1.0)));
  }
  out->revisited_cells = static_cast<int>(per_cell.size());
  if (out->revisited_cells < min_cells) return;
  double sum = 0.0, sum_squares = 0.0;
  for (double v : per_cell) {
    sum += v;
    sum_squares += v * v;
  }
  const double count = static_cast<double>(per_cell.size());
  const double average = sum / count;
  const double variance = std::max(0.0, sum_squares / count - average * average);
  const double standard_error = std::sqrt(variance / (count - 1.0));
  out->repeatable_t = standard_error > 0.0 ? average / standard_error : 0.0;
  const double share = ramp(out->repeatable_t, significance);
  out->repeatable = share > 0.0;
  out->repeatable_variance = share * std::max(0.0, average);
}

}  // namespace

double ramp(double z, double significance) {
  if (!(z > 1.0)) return 0.0;
  if (z >= significance) return 1.0;
  return (z - 1.0) / (significance - 1.0);
}

ResidualStructure analyse_residuals(const FittedSamples& fit,
                                    const UncertaintyOptions& options,
                                    double min_reciprocal_condition) {
  ResidualStructure out;
  const Eigen::VectorXd& d = *fit.distances;
  const Eigen::Matrix3Xd& u = *fit.directions;
  const Eigen::VectorXd& w = *fit.weights;
  const Eigen::Index n = d.size();
  const Eigen::Matrix3d shape_inverse = fit.ellipsoid.shape.inverse();
  const int blocks = static_cast<int>(
      std::min<Eigen::Index>(options.time_blocks, std::max<Eigen::Index>(1, n / 2)));
  const int k = parameter_count(fit.model);

  // One pass: the weighted information, its squared-weight twin, the block scores and the
  // inliers' residual sum of squares.
  GramSum<9, kInformationChunk, 2> informations;  // sum w g g^T, sum w^2 g g^T
  Matrix9d block_scores = Matrix9d::Zero();
  Vector9d block = Vector9d::Zero();
  Eigen::VectorXd relative(n);
  double sum_squares = 0.0, inliers = 0.0;
  int current_block = 0;
  for (Eigen::Index i = 0; i < n; ++i) {
    const int b = static_cast<int>(i * blocks / n);
    if (b != current_block) {
      block_scores.noalias() += block * block.transpose();
      block.setZero();
      current_block = b;
    }
    relative(i) = d(i) * (shape_inverse * u.col(i)).norm();
    if (!(w(i) > 0.0)) continue;
    const Vector9d g = distance_row(shape_inverse, u.col(i), d(i));
    informations.add_weighted(g, {w(i), w(i) * w(i)});
    block.noalias() += w(i) * d(i) * g;
    sum_squares += d(i) * d(i);
    inliers += 1.0;
  }
  block_scores.noalias() += block * block.transpose();
  const Matrix9d& information = informations.gram(0);
  const Matrix9d& information_squared = informations.gram(1);

  out.residual_sigma =
      std::sqrt(sum_squares / std::max(1.0, inliers - static_cast<double>(k)));
  std::int64_t differences = 0;
  out.white_sigma = second_difference_sigma(d, w, &differences);
  const double tolerance =
      options.significance * kMadRelativeError *
      std::sqrt(2.0 / std::max<double>(1.0, static_cast<double>(differences)));
  out.structured =
      differences > 0 && out.residual_sigma > out.white_sigma * (1.0 + tolerance);

  // The inverse of the reduced information, mapped back to theta: E (E' I_w E)^-1 E'.
  const Eigen::MatrixXd basis = model_basis(fit.model, fit.ellipsoid.shape);
  Matrix9d bread;
  out.conditioned = theta_covariance(information, basis, 1.0, min_reciprocal_condition,
                                     &bread, &out.reciprocal_condition);
  if (!out.conditioned) return out;
  auto sandwich = [&bread](const Matrix9d& middle) -> Matrix9d {
    return bread * middle * bread;
  };
  const double white = out.structured ? out.white_sigma : out.residual_sigma;
  out.white_covariance = white * white * sandwich(information_squared);
  const Matrix9d residual_covariance =
      out.residual_sigma * out.residual_sigma * sandwich(information_squared);

  // Block sandwich, with the small-sample factor B / (B - k) for the k fitted parameters
  // the block sums are centred by. Under white noise its size in the information metric
  // scatters about that of residual_covariance by sqrt(2 / (B - k)).
  const Matrix9d time = static_cast<double>(blocks) /
                        std::max(1.0, static_cast<double>(blocks - k)) *
                        sandwich(block_scores);
  const double white_size = (information * residual_covariance).trace();
  const double time_size = (information * time).trace();
  const double spread = std::sqrt(2.0 / std::max(1, blocks - k));
  const double z =
      blocks > k && white_size > 0.0 ? (time_size / white_size - 1.0) / spread : 0.0;
  const double share = ramp(z, options.significance);
  out.time_correlated = share > 0.0;
  out.time_covariance = residual_covariance + share * (time - residual_covariance);

  // Visits to a cell count as separate when they are further apart than twice the
  // residual's correlation time: then a disturbance correlated in time does not repeat
  // between them, while structure tied to the direction does.
  out.correlation_samples = correlation_lag(relative, w);
  const std::int64_t gap = 2 * out.correlation_samples;
  repeatable_variance(relative, u, w, options.repeat_cells, gap, options.significance,
                      options.min_revisited_cells, &out);
  if (out.repeatable_variance > 0.0) {
    // What the model's own parameters absorb of the symmetric model's change: its
    // least-squares projection in the information metric, E (E' I E)^-1 E' I.
    const Matrix9d projector = bread * information;
    out.absorbed_covariance =
        projector *
        absorbed_theta_covariance(fit.ellipsoid.shape, out.repeatable_variance / 8.0) *
        projector.transpose();
  }
  return out;
}

Matrix9d absorbed_theta_covariance(const Eigen::Matrix3d& shape, double per_coefficient) {
  static const std::array<Eigen::Matrix3d, 5> kDegreeTwo = degree_two_basis();
  Matrix9d covariance = Matrix9d::Zero();
  if (!(per_coefficient > 0.0)) return covariance;
  // Degree 1: the normalised harmonics sqrt(3) u_j, an offset M sqrt(3) e_j each.
  for (int j = 0; j < 3; ++j) {
    Vector9d change = Vector9d::Zero();
    change.head<3>() = std::sqrt(3.0) * shape.col(j);
    covariance.noalias() += per_coefficient * change * change.transpose();
  }
  // Degree 2: X solves M X + X M = 2 M D M; in M's eigenbasis X'_ij = 2 l_i l_j D'_ij /
  // (l_i + l_j).
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(shape);
  const Eigen::Matrix3d& v = eigen.eigenvectors();
  const Eigen::Vector3d& l = eigen.eigenvalues();
  for (const Eigen::Matrix3d& d : kDegreeTwo) {
    Eigen::Matrix3d x = v.transpose() * d * v;
    for (int i = 0; i < 3; ++i) {
      for (int k = 0; k < 3; ++k) x(i, k) *= 2.0 * l(i) * l(k) / (l(i) + l(k));
    }
    x = v * x * v.transpose();
    Vector9d change = Vector9d::Zero();
    change.tail<6>() = upper_triangle(0.5 * (x + x.transpose()));
    covariance.noalias() += per_coefficient * change * change.transpose();
  }
  return covariance;
}

}  // namespace magcal::internal
