// The nonlinearity guard (docs/bound.md, "Nonlinearity guard"): does the first-order
// uncertainty describe the fit? The covariance and the predicted heading error are
// first order in the parameter error; where the data leave the fit weakly determined (a
// cap of field directions, a short arc) the likelihood is far from quadratic over the
// parameters' spread, the estimate moves by far more than the covariance says, and the
// prediction is wrong however small it is.
//
// Statistic. The chosen model is refitted, from the fit itself, on two interleaved
// subsets of the samples (alternate samples of an evenly spaced subsample: both keep the
// log's coverage and time span), with the fit's weights and loss scale. The subsets are
// disjoint, so where the first-order uncertainty holds the refits' parameter difference
// d theta has covariance C = Sigma (W / W_a + W / W_b) (Sigma the fit's theta covariance,
// W its total weight, W_a and W_b the subsets'). The ratio is the difference in C's
// standard deviations, in quadrature per free parameter: sqrt(d theta' C^+ d theta / k),
// k = 4, 6 or 9. Stable, it is the root of a chi-square of k degrees of freedom over k
// (about 1; 0.44-1.54 on the 120-degree cap's symmetric fits); with the spread 10 times
// what C says, about 10. Beside it, the difference and C are mapped to heading over the
// attitudes of use as the prediction maps a covariance (heading_error.h, with
// d theta d theta' for the difference): what the refusal reports in degrees.
#ifndef MAGCAL_SRC_NONLINEARITY_GUARD_H_
#define MAGCAL_SRC_NONLINEARITY_GUARD_H_

#include <Eigen/Core>
#include <cstdint>

#include "magcal/fit.h"
#include "model_selection.h"

namespace magcal::internal {

struct StabilityCheck {
  bool checked = false;                   // false: not run
  bool converged = true;                  // both refits converged
  double refit_difference_deg = 0.0;      // RMS heading difference of the refits
  double predicted_difference_deg = 0.0;  // what the covariance predicts for it
  double ratio = 0.0;  // the normalised distance above (infinity if a refit failed)
  std::int64_t refit_samples = 0;  // samples in each subset
};

// Whether the guard runs for a fit: the check is on (max_refit_ratio > 0) and the chosen
// model conditioned but with a reciprocal condition below
// options.stability.check_below_reciprocal_condition (StabilityOptions).
bool should_check_stability(const ModelFit& chosen, const FitOptions& options);

// Refits `chosen` (conditioned, with its theta_covariance, heading_forms and weights) on
// two interleaved subsets of `raw` of at most options.stability.max_refit_samples each,
// with the fit's loss at `loss_scale` (raw units), and compares their difference with the
// prediction. Not checked (checked false) when `raw` has fewer than 2 (k + 1) samples for
// a model of k parameters.
StabilityCheck check_stability(const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
                               const ModelFit& chosen, double loss_scale,
                               const FitOptions& options);

}  // namespace magcal::internal

#endif  // MAGCAL_SRC_NONLINEARITY_GUARD_H_
