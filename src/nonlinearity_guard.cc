// The nonlinearity guard: two refits on interleaved subsets (nonlinearity_guard.h).
#include "nonlinearity_guard.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>

#include "refine.h"

namespace magcal::internal {
namespace {

// One subset's samples and weights, and the refit of `chosen` on them.
struct Subset {
  Eigen::Matrix3Xd raw;
  Eigen::VectorXd weights;
  RefineResult refit;
};

// sqrt(d' C^+ d / k) over the k eigen-directions of C that carry variance (the model's
// free parameters): the difference in standard deviations of its predicted covariance,
// in quadrature per free parameter. Infinity when C carries none.
double normalised_distance(const Vector9d& difference, const Matrix9d& covariance) {
  const Eigen::SelfAdjointEigenSolver<Matrix9d> eigen(covariance);
  const Vector9d variances = eigen.eigenvalues();
  const Vector9d along = eigen.eigenvectors().transpose() * difference;
  // Relative round-off of a 9 x 9 eigen-decomposition is about 1e-15: below 1e-12 of the
  // largest variance a direction is one the model keeps fixed (sphere, diagonal).
  double sum = 0.0;
  int free = 0;
  for (int i = 0; i < 9; ++i) {
    if (!(variances(i) > 1e-12 * variances(8))) continue;
    sum += along(i) * along(i) / variances(i);
    ++free;
  }
  return free > 0 ? std::sqrt(sum / free) : std::numeric_limits<double>::infinity();
}

}  // namespace

bool should_check_stability(const ModelFit& chosen, const FitOptions& options) {
  return options.stability.max_refit_ratio > 0.0 && chosen.conditioned &&
         chosen.reciprocal_condition < options.stability.check_below_reciprocal_condition;
}

StabilityCheck check_stability(const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
                               const ModelFit& chosen, double loss_scale,
                               const FitOptions& options) {
  StabilityCheck check;
  const Eigen::Index n = raw.cols();
  // Every step-th sample, alternately into subset a and b.
  const Eigen::Index per_subset =
      std::min<Eigen::Index>(n / 2, options.stability.max_refit_samples);
  if (per_subset < parameter_count(chosen.model) + 1) return check;
  const Eigen::Index step = std::max<Eigen::Index>(1, n / (2 * per_subset));
  Subset subsets[2];
  for (Subset& subset : subsets) {
    subset.raw.resize(3, per_subset);
    subset.weights.resize(per_subset);
  }
  for (Eigen::Index k = 0; k < 2 * per_subset; ++k) {
    const Eigen::Index i = k * step;
    Subset& subset = subsets[k % 2];
    subset.raw.col(k / 2) = raw.col(i);
    subset.weights(k / 2) = chosen.weights(i);
  }
  check.checked = true;
  check.refit_samples = per_subset;
  RefineOptions refine_options;
  refine_options.model = chosen.model;
  refine_options.loss = options.loss;
  refine_options.loss_scale = loss_scale;
  refine_options.max_iterations = options.max_iterations;
  refine_options.num_threads = 1;  // a few hundred samples: one block
  for (Subset& subset : subsets) {
    refine_options.weights = &subset.weights;
    subset.refit = refine(subset.raw, chosen.ellipsoid, refine_options);
    check.converged = check.converged && subset.refit.success;
  }
  // Disjoint subsets: to first order cov(difference) = Sigma (W / W_a + W / W_b).
  const double total = chosen.weights.sum();
  const Matrix9d predicted = chosen.theta_covariance * (total / subsets[0].weights.sum() +
                                                        total / subsets[1].weights.sum());
  check.predicted_difference_deg =
      predict_heading_error(chosen.heading_forms, predicted).use_deg;
  if (!check.converged) {
    check.refit_difference_deg = check.ratio = std::numeric_limits<double>::infinity();
    return check;
  }
  const Vector9d difference =
      theta_from(subsets[0].refit.ellipsoid.centre, subsets[0].refit.ellipsoid.shape) -
      theta_from(subsets[1].refit.ellipsoid.centre, subsets[1].refit.ellipsoid.shape);
  check.refit_difference_deg =
      predict_heading_error(chosen.heading_forms, difference * difference.transpose())
          .use_deg;
  check.ratio = normalised_distance(difference, predicted);
  return check;
}

}  // namespace magcal::internal
