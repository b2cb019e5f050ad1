// The nonlinearity guard (nonlinearity_guard.h, docs/bound.md "Nonlinearity guard"):
// refits on interleaved halves of the data against what the first-order uncertainty
// predicts for their difference.
//  - On the stability suite's motions (issue 12: flat +-20 deg, upper hemisphere, sphere
//    with 2 % outliers, the 120-degree cap; 20 draws of 800 samples with 2 % noise) the
//    guard does not flag the fit in at least 19 of 20 draws, with the check forced on
//    where the default leaves it off.
//  - The cap's fit is stable: the guard runs there (its information is weakly
//    conditioned) and passes it, because the first-order prediction holds (the RMS over
//    the draws of the actual 3-D direction error over the sphere against the predicted
//    one), and the cap is refused by the heading limit, not by the guard.
//  - The statistic tells an uncertainty that does not describe the fit: with the chosen
//    model's covariance stated 100 times too small (its spread 10 times), the guard
//    flags at least 19 of 20 draws, from the same refits.
#include "nonlinearity_guard.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>

#include "algebraic_fit.h"
#include "direction_balance.h"
#include "magcal/fit.h"
#include "magcal/simulate.h"
#include "model_selection.h"
#include "uncertainty.h"

namespace magcal {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kDraws = 20;
// Issue 12's stability rule: one verdict in at least 19 of 20 draws.
constexpr int kMinAgreeing = 19;

SimulationOptions motion(Trajectory trajectory, std::uint64_t seed) {
  SimulationOptions options;
  options.truth = thesis_truth();
  options.trajectory = trajectory;
  options.samples = 800;
  options.noise_sigma = 0.02 * options.truth.field_strength;
  options.seed = seed;
  if (trajectory == Trajectory::kYawOnly) {
    options.max_tilt_deg = 20.0;
    options.inclination_deg = 40.0;
  }
  if (trajectory == Trajectory::kCap) options.cap_half_angle_deg = 60.0;
  return options;
}

bool flagged(const FitSummary& summary, const FitOptions& options) {
  return summary.stability_checked &&
         !(summary.refit_ratio <= options.stability.max_refit_ratio);
}

struct Tally {
  int accepted = 0;
  int checked = 0;
  int flagged = 0;
  double min_ratio = 0.0;  // over the checked draws (0 when none)
  double max_ratio = 0.0;
};

Tally tally(Trajectory trajectory, double outlier_fraction, const FitOptions& options) {
  Tally t;
  t.min_ratio = std::numeric_limits<double>::infinity();
  for (int draw = 1; draw <= kDraws; ++draw) {
    SimulationOptions simulation = motion(trajectory, static_cast<std::uint64_t>(draw));
    simulation.outlier_fraction = outlier_fraction;
    const FitSummary summary = fit(simulate(simulation).raw, options);
    t.accepted += summary.ok() ? 1 : 0;
    t.checked += summary.stability_checked ? 1 : 0;
    t.flagged += flagged(summary, options) ? 1 : 0;
    if (!summary.stability_checked) continue;
    t.min_ratio = std::min(t.min_ratio, summary.refit_ratio);
    t.max_ratio = std::max(t.max_ratio, summary.refit_ratio);
  }
  if (t.checked == 0) t.min_ratio = 0.0;
  std::printf("%s: accepted %d, checked %d, flagged %d, ratio %.2f-%.2f\n",
              to_string(trajectory), t.accepted, t.checked, t.flagged, t.min_ratio,
              t.max_ratio);
  return t;
}

// The check forced on whatever the conditioning.
FitOptions always_checked() {
  FitOptions options;
  options.stability.check_below_reciprocal_condition = 1.0;
  return options;
}

TEST(NonlinearityGuard, FlatSweepIsNotFlagged) {
  const Tally t = tally(Trajectory::kYawOnly, 0.0, FitOptions());
  EXPECT_EQ(t.checked, kDraws);  // a flat sweep is weakly conditioned: the guard runs
  EXPECT_LE(t.flagged, kDraws - kMinAgreeing);
  EXPECT_GE(t.accepted, kMinAgreeing);
}

TEST(NonlinearityGuard, UpperHemisphereIsNotFlagged) {
  const Tally t = tally(Trajectory::kUpperHemisphere, 0.0, FitOptions());
  EXPECT_EQ(t.checked, kDraws);
  EXPECT_LE(t.flagged, kDraws - kMinAgreeing);
  EXPECT_GE(t.accepted, kMinAgreeing);
}

TEST(NonlinearityGuard, SphereWithOutliersIsNotFlagged) {
  // A full sphere is well conditioned (reciprocal condition about 0.4): by default the
  // guard does not run; forced on, it passes the fit.
  const Tally by_default = tally(Trajectory::kTumble, 0.02, FitOptions());
  EXPECT_EQ(by_default.checked, 0);
  EXPECT_GE(by_default.accepted, kMinAgreeing);
  const Tally forced = tally(Trajectory::kTumble, 0.02, always_checked());
  EXPECT_EQ(forced.checked, kDraws);
  EXPECT_LE(forced.flagged, kDraws - kMinAgreeing);
  EXPECT_GE(forced.accepted, kMinAgreeing);
}

TEST(NonlinearityGuard, TheCapsFitIsStableAndRefusedByTheHeadingLimit) {
  // With a loose heading limit the cap's fit is accepted: the guard runs and passes it,
  // and the first-order prediction it checks holds (RMS over the draws of the actual
  // 3-D direction error over the sphere against the predicted one; a 20-draw RMS of a
  // chi of about 9 degrees of freedom scatters by about 6 %, bounds as fit_test's
  // AcceptsALowNoiseCapItPinsDown). Under the default limit of 2 deg the prediction
  // (3.4-4.9 deg over every attitude) refuses it (verdict_stability_test).
  FitOptions loose;
  loose.max_heading_error_deg = 20.0;
  int checked = 0, not_flagged = 0;
  double actual = 0.0, predicted = 0.0;
  for (int draw = 1; draw <= kDraws; ++draw) {
    const Simulation simulation =
        simulate(motion(Trajectory::kCap, static_cast<std::uint64_t>(draw)));
    const FitSummary summary = fit(simulation.raw, loose);
    ASSERT_TRUE(summary.ok()) << "draw " << draw << ": " << summary.message;
    checked += summary.stability_checked ? 1 : 0;
    not_flagged += flagged(summary, loose) ? 0 : 1;
    const double error =
        internal::direction_error_deg(simulation.truth, summary.calibration);
    actual += error * error;
    predicted +=
        summary.predicted_direction_error_deg * summary.predicted_direction_error_deg;
  }
  const double ratio = std::sqrt(actual / predicted);
  std::printf(
      "cap: checked %d, not flagged %d, actual / predicted direction error %.2f\n",
      checked, not_flagged, ratio);
  EXPECT_EQ(checked, kDraws);
  EXPECT_GE(not_flagged, kMinAgreeing);
  EXPECT_GT(ratio, 0.7);
  EXPECT_LT(ratio, 1.4);
}

// The chosen model of a cap draw as fit() builds it (symmetric, direction-balanced,
// Huber at the estimated scale), with its uncertainty, and the loss scale.
struct CapFit {
  Eigen::Matrix3Xd raw;
  internal::ModelFit fit;
  double loss_scale = 0.0;
};

CapFit cap_fit(std::uint64_t seed, const FitOptions& options,
               const internal::HeadingContext& context) {
  CapFit out;
  out.raw = simulate(motion(Trajectory::kCap, seed)).raw;
  const internal::AlgebraicFit start =
      internal::algebraic_start(out.raw, Model::kSymmetric, options);
  Eigen::VectorXd distances;
  Eigen::Matrix3Xd directions;
  internal::project_all(out.raw, start, &distances, &directions);
  const Eigen::VectorXd weights =
      internal::direction_balance_weights(directions, options.balance);
  out.loss_scale = internal::loss_scale_from(distances, start, options.robust);
  out.fit = internal::fit_model(out.raw, Model::kSymmetric, start, options,
                                out.loss_scale, weights);
  internal::assess(options, context, &out.fit);
  return out;
}

TEST(NonlinearityGuard, FlagsAnUncertaintyThatDoesNotDescribeTheFit) {
  const FitOptions options;
  internal::HeadingContext context;
  context.inclination_rad = kDefaultInclinationDeg * kPi / 180.0;
  int honest_passed = 0, understated_flagged = 0;
  for (int draw = 1; draw <= kDraws; ++draw) {
    CapFit cap = cap_fit(static_cast<std::uint64_t>(draw), options, context);
    ASSERT_TRUE(cap.fit.ok && cap.fit.conditioned) << "draw " << draw;
    ASSERT_TRUE(internal::should_check_stability(cap.fit, options));
    const internal::StabilityCheck honest =
        internal::check_stability(cap.raw, cap.fit, cap.loss_scale, options);
    cap.fit.theta_covariance /= 100.0;  // the spread stated 10 times too small
    const internal::StabilityCheck understated =
        internal::check_stability(cap.raw, cap.fit, cap.loss_scale, options);
    std::printf("draw %2d: ratio %.2f (%.3g against %.3g deg), understated %.2f\n", draw,
                honest.ratio, honest.refit_difference_deg,
                honest.predicted_difference_deg, understated.ratio);
    ASSERT_TRUE(honest.checked && honest.converged);
    // The same refits: only the prediction changed.
    EXPECT_NEAR(understated.refit_difference_deg, honest.refit_difference_deg,
                1e-9 * honest.refit_difference_deg);
    honest_passed += honest.ratio <= options.stability.max_refit_ratio ? 1 : 0;
    understated_flagged += understated.ratio > options.stability.max_refit_ratio ? 1 : 0;
  }
  EXPECT_GE(honest_passed, kMinAgreeing);
  EXPECT_GE(understated_flagged, kMinAgreeing);
}

TEST(NonlinearityGuard, RefusalSaysWhatWasSeen) {
  // A threshold below any ratio refuses the cap's fit as unstable, with the figures and
  // the coverage's rotation hint.
  FitOptions options;
  options.max_heading_error_deg = 20.0;
  options.stability.max_refit_ratio = 1e-6;
  const FitSummary summary = fit(simulate(motion(Trajectory::kCap, 1)).raw, options);
  ASSERT_FALSE(summary.ok());
  EXPECT_EQ(summary.status, FitStatus::kIllConditioned);
  EXPECT_NE(summary.message.find("refits on halves of the data differ by"),
            std::string::npos)
      << summary.message;
  EXPECT_NE(summary.message.find("the fit is unstable"), std::string::npos);
  EXPECT_NE(summary.message.find("rotate"), std::string::npos) << summary.message;
  // Off: the same data are accepted under the loose heading limit.
  options.stability.max_refit_ratio = 0.0;
  const FitSummary unchecked = fit(simulate(motion(Trajectory::kCap, 1)).raw, options);
  EXPECT_TRUE(unchecked.ok()) << unchecked.message;
  EXPECT_FALSE(unchecked.stability_checked);
}

TEST(NonlinearityGuard, OptionsAreValidated) {
  FitOptions options;
  std::string why;
  options.stability.max_refit_ratio = -1.0;
  EXPECT_FALSE(options.Validate(&why));
  EXPECT_NE(why.find("stability.max_refit_ratio"), std::string::npos) << why;
  options = FitOptions();
  options.stability.check_below_reciprocal_condition = 2.0;
  EXPECT_FALSE(options.Validate(&why));
  options = FitOptions();
  options.stability.max_refit_samples = 5;
  EXPECT_FALSE(options.Validate(&why));
}

}  // namespace
}  // namespace magcal
