// Cramer-Rao bound of a calibration, and reusable accuracy checks against it.
//
// The bound (docs/bound.md): for samples m_i = b + M u_i + noise with isotropic Gaussian
// noise of standard deviation sigma per axis and the true directions u_i as nuisance
// parameters, any unbiased estimator of theta = (b, M upper 6) has covariance at least
//   sigma^2 (E^T I E)^-1  (mapped back by the model basis E),
// with I = internal::information_matrix at the TRUE (b, M) and the TRUE directions.
//
// Typical use in an accuracy test (50 trials, fixed seed):
//
//   test_support::AccuracyTally tally;
//   for (int trial = 0; trial < kTrials; ++trial) {
//     const Simulation simulation = simulate(options_with_seed(trial));
//     const test_support::Bound bound = test_support::cramer_rao_bound(
//         simulation.truth, clean_directions(simulation),
//         test_support::effective_sigma(options.noise_sigma, options.quantisation));
//     const FitSummary summary = fit(simulation.raw, fit_options);
//     ASSERT_TRUE(summary.ok()) << summary.message;
//     EXPECT_TRUE(test_support::Recovers(simulation.truth, summary.calibration, bound));
//     tally.add(simulation.truth, summary.calibration, bound,
//               summary.predicted_heading_error_deg);
//   }
//   EXPECT_TRUE(test_support::WithinBound(tally, 1.15)) << tally.Describe();
//   EXPECT_TRUE(test_support::PredictionMatches(tally, 1.5));
//
// Statistics to keep in mind when choosing a factor: even an efficient estimator's mean
// squared error over K trials scatters about the bound with relative standard deviation
// AccuracyTally::mse_ratio_sd() (sqrt(2 tr(Sigma^2)) / tr(Sigma) / sqrt(K) for Gaussian
// errors: 0.2 when one parameter dominates and K = 50). WithinBound() reports it so that
// a failure can be told apart from bad luck. The bound is also for UNBIASED estimators:
// the maximum-likelihood fit has a curvature bias of about sigma^2 / r in the radius
// (independent of N; docs/bound.md), which adds to the squared scale error but not to
// the direction error (an isotropic scale does not turn directions).
#ifndef MAGCAL_TESTS_SUPPORT_CRLB_H_
#define MAGCAL_TESTS_SUPPORT_CRLB_H_

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cmath>
#include <string>

#include "magcal/calibration.h"
#include "magcal/fit.h"
#include "uncertainty.h"

namespace magcal::test_support {

// Noise sigma a quantised sensor effectively has: sqrt(sigma^2 + step^2 / 12) (uniform
// rounding error of a step of `quantisation`, independent of the Gaussian noise).
double effective_sigma(double noise_sigma, double quantisation);

struct Bound {
  // Whether the information is invertible (reciprocal condition above 1e-14 after unit
  // scaling). When false every figure below is +infinity (nothing can be estimated).
  bool ok = false;
  double reciprocal_condition = 0.0;
  // CRLB of theta = (b, M upper 6), raw units squared.
  internal::Matrix9d theta_covariance = internal::Matrix9d::Zero();
  // The same mapped to FitSummary::covariance's (b, W upper 6) by the delta method.
  internal::Matrix9d calibration_covariance = internal::Matrix9d::Zero();
  // trace(theta_covariance): the least mean squared theta error, raw units squared.
  double theta_mse = 0.0;
  // The bound-implied RMS angle between calibrated and true field direction over the
  // sphere (internal::predicted_direction_error_deg at the CRLB), degrees.
  double direction_error_deg = 0.0;
  // The convention of calibration_covariance: W normalised or W = F M^-1 with F given.
  bool field_given = false;
  // Q with direction error^2 = dtheta^T Q dtheta (rad^2), for the statistics below.
  internal::Matrix9d direction_form = internal::Matrix9d::Zero();
};

// The CRLB for `truth` with true unit directions `directions` (3 x N; e.g.
// Simulation::directions, leaving out the outlier samples) and per-axis noise sigma (raw
// units), for the free parameters of `model` (not kAuto). field_given: W = F M^-1 with
// F = truth.field_strength fixed, else normalised (det W = 1), for
// calibration_covariance only; theta's bound does not depend on it.
Bound cramer_rao_bound(const Calibration& truth,
                       const Eigen::Ref<const Eigen::Matrix3Xd>& directions, double sigma,
                       Model model = Model::kSymmetric, bool field_given = false);

// theta = (b, M upper 6) of a calibration, M = F W^-1: what the bound is about.
internal::Vector9d theta_of(const Calibration& calibration);

// One trial: the estimate is a valid calibration (Calibration::Validate), and each free
// parameter of theta lies within `sigmas` bound standard deviations of the truth (as a
// whitened error along the bound's principal axes, so correlated parameters are judged
// jointly). An efficient estimator fails with probability about k * 2 Phi(-sigmas):
// 5e-6 for 9 parameters at the default 5. Use it to catch a wild trial; use AccuracyTally
// for the efficiency claims.
::testing::AssertionResult Recovers(const Calibration& truth, const Calibration& estimate,
                                    const Bound& bound, double sigmas = 5.0);

// EXPECT_TRUE(Recovers(...)), for call sites that prefer a statement.
void ExpectRecovers(const Calibration& truth, const Calibration& estimate,
                    const Bound& bound, double sigmas = 5.0);

// Mean squared error of one group of parameters over trials, against the bound.
struct MseRatio {
  double squared_error = 0.0;   // sum over trials of |error|^2
  double bound = 0.0;           // sum over trials of trace(Sigma): the bound's share
  double bound_variance = 0.0;  // sum of Var(|e|^2) = 2 tr(Sigma^2) for e ~ N(0, Sigma)

  void add(const Eigen::Ref<const Eigen::VectorXd>& error,
           const Eigen::Ref<const Eigen::MatrixXd>& covariance);
  // False when the bound is zero (the model fixes these parameters): nothing to compare.
  bool applies() const { return bound > 0.0; }
  // squared_error / bound: 1 for an efficient unbiased estimator.
  double ratio() const { return squared_error / bound; }
  // The standard deviation ratio() would show for an efficient unbiased estimator with
  // Gaussian errors over these trials: sampling noise, not bias.
  double ratio_sd() const { return std::sqrt(bound_variance) / bound; }
};

// Accumulates trials for the suite-level claims. The groups:
//   offset     b, raw units;
//   soft_iron  W upper 6, in the convention of the bound (normalised det W = 1, or W = F
//              M^-1 with the given field), the truth converted to it;
//   theta      (b, M upper 6), raw units: includes the radius, so the ML fit's curvature
//              bias sigma^2 / r shows here (docs/bound.md) and not in the other groups
//              when W is normalised;
//   direction  the squared direction error over the sphere (rad^2) against trace(Q
//   Sigma).
class AccuracyTally {
 public:
  // Adds one trial. predicted_deg: the fit's predicted_heading_error_deg (< 0: none).
  // A non-finite estimate (or a bound that is not ok) counts in non_finite() and adds
  // nothing else.
  void add(const Calibration& truth, const Calibration& estimate, const Bound& bound,
           double predicted_deg = -1.0);

  int trials() const { return trials_; }
  int non_finite() const { return non_finite_; }
  const MseRatio& offset() const { return offset_; }
  const MseRatio& soft_iron() const { return soft_iron_; }
  const MseRatio& theta() const { return theta_; }
  const MseRatio& direction() const { return direction_; }

  // theta().ratio() and its sampling sd.
  double mse_ratio() const { return theta_.ratio(); }
  double mse_ratio_sd() const { return theta_.ratio_sd(); }
  // sqrt(direction().ratio()): RMS heading error over the bound-implied one, and its
  // sampling sd (to first order half the relative sd of the mean square).
  double direction_ratio() const { return std::sqrt(direction_.ratio()); }
  double direction_ratio_sd() const { return 0.5 * direction_.ratio_sd(); }
  // Observed and bound-implied RMS direction error over the trials, degrees.
  double rms_direction_error_deg() const;
  double rms_bound_direction_error_deg() const;
  // RMS of the fit's predicted heading error over the trials (0 when none was added).
  double rms_predicted_deg() const;
  std::string Describe() const;

 private:
  int trials_ = 0;
  int non_finite_ = 0;
  int predictions_ = 0;
  MseRatio offset_, soft_iron_, theta_, direction_;
  double squared_predicted_ = 0.0;  // deg^2
};

// No non-finite trial, and the offset, soft-iron (where the model frees it) and
// direction ratios are all <= factor: the "(b, W-sym) within 1.15 x the bound"
// and "RMS heading error within 1.15 x the bound-implied one". The message gives every
// ratio with its sampling standard deviation. theta's ratio is reported, not checked.
::testing::AssertionResult WithinBound(const AccuracyTally& tally, double factor);
// The fit's predicted heading error agrees with the observed RMS within `factor` either
// way (observed / predicted in [1 / factor, factor]).
::testing::AssertionResult PredictionMatches(const AccuracyTally& tally, double factor);

}  // namespace magcal::test_support

#endif  // MAGCAL_TESTS_SUPPORT_CRLB_H_
