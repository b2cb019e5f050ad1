// Accuracy suite (issue 3): the fit against the Cramer-Rao bound on simulated data.
//
// Each scenario runs kTrials trials with a fixed seed. Claims, with their tolerances:
//  - well-posed scenarios: mean squared parameter error <= 1.15 x the CRLB and RMS
//    heading error <= 1.15 x the bound-implied one (test_support::WithinBound). The ML
//    estimator is asymptotically efficient; Huber at 2 sigma costs about 1 % of variance
//    on Gaussian noise, the noise estimate a further ~1/N. The sampling standard
//    deviation of the ratio over the trials is printed with each result
//    (AccuracyTally::Describe); kTrials is chosen so that it stays near 0.05-0.1, well
//    inside the 15 % margin.
//  - predicted heading error within 1.5 x of the observed RMS either way.
//  - outlier bursts: error within 1.2 x that of the same data without the bursts.
//  - the 120 degree cap and the flat sweep are refused, with a hint.
//  - no trial returns a non-finite number.
// The whole suite is labelled `slow` (tests/CMakeLists.txt); AccuracySmoke runs a few
// trials of each path under the sanitizers: the same file built as accuracy_smoke_test
// with MAGCAL_ACCURACY_SMOKE_ONLY.
#include <ceres/ceres.h>
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "algebraic_fit.h"
#include "magcal/fit.h"
#include "magcal/simulate.h"
#include "support/crlb.h"
#include "uncertainty.h"

namespace magcal {
namespace {

constexpr std::uint64_t kSeed = 31337;
// Trials per scenario: the issue asks for at least 50; 100 halves the sampling noise of
// the MSE ratio (its sd is sqrt(2 / (k_eff * trials)), k_eff the number of parameters
// that contribute, between 1 and 9).
constexpr int kTrials = 100;
// Samples per trial: enough for the asymptotics (the bias of O(sigma^2 / r) stays far
// below the standard deviation sigma / sqrt(N)), few enough to keep the suite fast.
constexpr std::int64_t kSamples = 1500;
constexpr double kBoundFactor = 1.15;
constexpr double kPredictionFactor = 1.5;
constexpr double kOutlierFactor = 1.2;
constexpr double kNoise = 0.3;  // uT per axis: 0.65 % of the thesis field

struct Scenario {
  std::string name;
  Trajectory trajectory = Trajectory::kTumble;
  Calibration truth = thesis_truth();
  double noise_sigma = kNoise;
  double quantisation = 0.0;
  double outlier_fraction = 0.0;
  double max_tilt_deg = 20.0;
  double cap_half_angle_deg = 60.0;
};

std::ostream& operator<<(std::ostream& out, const Scenario& scenario) {
  return out << scenario.name;
}

SimulationOptions simulation_options(const Scenario& scenario, int trial) {
  SimulationOptions options;
  options.truth = scenario.truth;
  options.trajectory = scenario.trajectory;
  options.samples = kSamples;
  options.noise_sigma = scenario.noise_sigma;
  options.quantisation = scenario.quantisation;
  options.outlier_fraction = scenario.outlier_fraction;
  options.max_tilt_deg = scenario.max_tilt_deg;
  options.cap_half_angle_deg = scenario.cap_half_angle_deg;
  options.seed = kSeed + static_cast<std::uint64_t>(trial) * 7919;
  return options;
}

// The true directions of the clean samples (the bound is about them).
Eigen::Matrix3Xd clean_directions(const Simulation& simulation) {
  Eigen::Matrix3Xd directions(3, simulation.directions.cols());
  Eigen::Index kept = 0;
  for (Eigen::Index i = 0; i < simulation.directions.cols(); ++i) {
    if (simulation.outlier[static_cast<std::size_t>(i)]) continue;
    directions.col(kept++) = simulation.directions.col(i);
  }
  directions.conservativeResize(3, kept);
  return directions;
}

Scenario full_sphere() {
  Scenario s;
  s.name = "full_sphere";
  return s;
}
Scenario upper_hemisphere() {
  Scenario s;
  s.name = "upper_hemisphere";
  s.trajectory = Trajectory::kUpperHemisphere;
  return s;
}
Scenario strong_soft_iron() {
  Scenario s;
  s.name = "strong_soft_iron";
  s.truth = make_distortion({-14.0, 0.4, -74.6}, {0.4, 1.0, 1.6}, {0.3, -0.5, 0.2}, 46.0);
  return s;
}
Scenario large_offset() {
  Scenario s;
  s.name = "large_offset";
  // |b| = 4 x the field.
  const Eigen::Vector3d direction = Eigen::Vector3d(1.0, -2.0, 0.5).normalized();
  s.truth =
      make_distortion(4.0 * 46.0 * direction, {0.9, 1.05, 1.1}, {0.1, 0.2, -0.1}, 46.0);
  return s;
}
Scenario quantised() {
  Scenario s;
  s.name = "ak8963_quantisation";
  // 0.15 uT per count with little analogue noise: the rounding error (0.043 uT RMS) is
  // a sizeable part of the total (effective sigma 0.11 uT).
  s.noise_sigma = 0.1;
  s.quantisation = 0.15;
  return s;
}
Scenario flat() {
  Scenario s;
  s.name = "flat_yaw_20deg";
  s.trajectory = Trajectory::kYawOnly;
  return s;
}
Scenario cap() {
  Scenario s;
  s.name = "cap_120deg";
  s.trajectory = Trajectory::kCap;
  return s;
}

struct TrialResult {
  FitSummary summary;
  Simulation simulation;
  test_support::Bound bound;
};

TrialResult run_trial(const Scenario& scenario, int trial, const FitOptions& options) {
  TrialResult result;
  result.simulation = simulate(simulation_options(scenario, trial));
  result.bound = test_support::cramer_rao_bound(
      result.simulation.truth, clean_directions(result.simulation),
      test_support::effective_sigma(scenario.noise_sigma, scenario.quantisation));
  result.summary = fit(result.simulation.raw, options);
  return result;
}

bool all_finite(const FitSummary& summary) {
  return summary.calibration.offset.allFinite() &&
         summary.calibration.soft_iron.allFinite() &&
         std::isfinite(summary.calibration.field_strength) &&
         summary.covariance.allFinite() &&
         std::isfinite(summary.predicted_heading_error_deg) &&
         std::isfinite(summary.rms_after) && std::isfinite(summary.noise_sigma);
}

#ifndef MAGCAL_ACCURACY_SMOKE_ONLY
class WellPosed : public ::testing::TestWithParam<Scenario> {};

TEST_P(WellPosed, ReachesTheBoundAndPredictsItsError) {
  const Scenario& scenario = GetParam();
  test_support::AccuracyTally tally;
  for (int trial = 0; trial < kTrials; ++trial) {
    const TrialResult result = run_trial(scenario, trial, FitOptions());
    ASSERT_TRUE(result.summary.ok())
        << scenario.name << " trial " << trial << ": " << result.summary.message;
    ASSERT_TRUE(all_finite(result.summary)) << scenario.name << " trial " << trial;
    EXPECT_TRUE(test_support::Recovers(result.simulation.truth,
                                       result.summary.calibration, result.bound))
        << scenario.name << " trial " << trial;
    tally.add(result.simulation.truth, result.summary.calibration, result.bound,
              result.summary.predicted_direction_error_deg);
  }
  EXPECT_TRUE(test_support::WithinBound(tally, kBoundFactor)) << scenario.name;
  EXPECT_TRUE(test_support::PredictionMatches(tally, kPredictionFactor)) << scenario.name;
  std::printf("%s: %s\n", scenario.name.c_str(), tally.Describe().c_str());
}

INSTANTIATE_TEST_SUITE_P(Accuracy, WellPosed,
                         ::testing::Values(full_sphere(), upper_hemisphere(),
                                           strong_soft_iron(), large_offset(),
                                           quantised()),
                         [](const auto& info) { return info.param.name; });

// The coverage rule of a user who asks for one (--min-coverage 50): the default verdict
// is the predicted heading error over the attitudes of use alone, which accepts the
// 120-degree cap at this noise (0.94-1.0 deg over every attitude; the fit is stable here,
// tests/fit_test.cc AcceptsALowNoiseCapItPinsDown) and the flat sweep (a vehicle).
FitOptions coverage_rule() {
  FitOptions options;
  options.min_coverage = 0.5;
  return options;
}

// Refused in every trial under the coverage rule, with a hint to rotate.
void ExpectRefused(const Scenario& scenario, int trials) {
  for (int trial = 0; trial < trials; ++trial) {
    const TrialResult result = run_trial(scenario, trial, coverage_rule());
    EXPECT_FALSE(result.summary.ok())
        << scenario.name << " trial " << trial << " accepted: " << result.summary.message;
    EXPECT_TRUE(result.summary.status == FitStatus::kIllConditioned ||
                result.summary.status == FitStatus::kHeadingErrorTooLarge)
        << to_string(result.summary.status);
    EXPECT_NE(result.summary.message.find("rotate"), std::string::npos)
        << result.summary.message;
    EXPECT_TRUE(std::isfinite(result.summary.predicted_heading_error_deg));
  }
}

TEST(Accuracy, CapOf120DegreesIsRefusedUnderACoverageRule) {
  ExpectRefused(cap(), kTrials);
}

TEST(Accuracy, FlatSweepIsRefusedUnderACoverageRuleButItsEstimateIsEfficient) {
  // Refused under a coverage rule (coverage about 32 %), but the estimate is the ML one:
  // it reaches the bound, and the prediction matches what it does. (By default, at this
  // inclination of 60 deg and without an accelerometer, the verdict is over every
  // attitude: 2.0 deg, at the limit; tests/verdict_stability_test.cc accepts the flat
  // sweep at inclination 40, where its sweep axis is seen.)
  const Scenario scenario = flat();
  ExpectRefused(scenario, kTrials);
  test_support::AccuracyTally tally;
  for (int trial = 0; trial < kTrials; ++trial) {
    const TrialResult result = run_trial(scenario, trial, FitOptions());
    ASSERT_TRUE(all_finite(result.summary));
    tally.add(result.simulation.truth, result.summary.calibration, result.bound,
              result.summary.predicted_direction_error_deg);
  }
  EXPECT_TRUE(test_support::WithinBound(tally, kBoundFactor));
  EXPECT_TRUE(test_support::PredictionMatches(tally, kPredictionFactor));
  std::printf("%s: %s\n", scenario.name.c_str(), tally.Describe().c_str());
}

TEST(Accuracy, OutlierBurstsCostLittle) {
  // 2 % of the samples in bursts of 20, each a disturbance of field size. The same
  // simulation without the bursts (same seed: identical clean samples) is the reference.
  Scenario with = full_sphere();
  with.name = "outlier_bursts";
  with.outlier_fraction = 0.02;
  const Scenario without = full_sphere();
  double squared_with = 0.0, squared_without = 0.0;
  double direction_with = 0.0, direction_without = 0.0;
  test_support::AccuracyTally tally;
  for (int trial = 0; trial < kTrials; ++trial) {
    const TrialResult dirty = run_trial(with, trial, FitOptions());
    const TrialResult clean = run_trial(without, trial, FitOptions());
    ASSERT_TRUE(dirty.summary.ok()) << dirty.summary.message;
    ASSERT_TRUE(clean.summary.ok()) << clean.summary.message;
    ASSERT_TRUE(all_finite(dirty.summary));
    const Calibration& truth = clean.simulation.truth;
    squared_with += (test_support::theta_of(dirty.summary.calibration) -
                     test_support::theta_of(truth))
                        .squaredNorm();
    squared_without += (test_support::theta_of(clean.summary.calibration) -
                        test_support::theta_of(truth))
                           .squaredNorm();
    direction_with +=
        std::pow(internal::direction_error_deg(truth, dirty.summary.calibration), 2);
    direction_without +=
        std::pow(internal::direction_error_deg(truth, clean.summary.calibration), 2);
    tally.add(truth, dirty.summary.calibration, dirty.bound,
              dirty.summary.predicted_direction_error_deg);
  }
  EXPECT_LE(std::sqrt(squared_with), kOutlierFactor * std::sqrt(squared_without));
  EXPECT_LE(std::sqrt(direction_with), kOutlierFactor * std::sqrt(direction_without));
  EXPECT_TRUE(test_support::PredictionMatches(tally, kPredictionFactor));
  std::printf(
      "outliers: RMS theta error %.4g vs %.4g clean; RMS direction %.4g vs %.4g deg\n",
      std::sqrt(squared_with / kTrials), std::sqrt(squared_without / kTrials),
      std::sqrt(direction_with / kTrials), std::sqrt(direction_without / kTrials));
}

// The usual calibrated-space residual |W (m - b)| - 1, for comparison only.
struct CalibratedSpaceResidual {
  explicit CalibratedSpaceResidual(const Eigen::Vector3d& raw) : raw(raw) {}
  template <typename T>
  bool operator()(const T* p, T* residual) const {
    Eigen::Matrix<T, 3, 3> w;
    w << p[3], p[4], p[5], p[4], p[6], p[7], p[5], p[7], p[8];
    const Eigen::Matrix<T, 3, 1> b(p[0], p[1], p[2]);
    residual[0] = (w * (raw.cast<T>() - b)).norm() - T(1.0);
    return true;
  }
  Eigen::Vector3d raw;
};

Calibration calibrated_space_fit(const Eigen::Matrix3Xd& raw) {
  const internal::AlgebraicFit start = internal::algebraic_fit(raw, Model::kSymmetric);
  const Eigen::Matrix3d w0 = start.shape.inverse();
  double p[9] = {start.centre(0), start.centre(1), start.centre(2), w0(0, 0), w0(0, 1),
                 w0(0, 2),        w0(1, 1),        w0(1, 2),        w0(2, 2)};
  ceres::Problem problem;
  for (Eigen::Index i = 0; i < raw.cols(); ++i) {
    problem.AddResidualBlock(
        new ceres::AutoDiffCostFunction<CalibratedSpaceResidual, 1, 9>(
            new CalibratedSpaceResidual(raw.col(i))),
        nullptr, p);
  }
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_QR;
  options.logging_type = ceres::SILENT;
  options.function_tolerance = 1e-12;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  Eigen::Matrix3d w;
  w << p[3], p[4], p[5], p[4], p[6], p[7], p[5], p[7], p[8];
  return internal::calibration_from(Eigen::Vector3d(p[0], p[1], p[2]), w.inverse(), false,
                                    0.0);
}

TEST(Accuracy, CalibratedSpaceResidualIsWorseOnTheUpperHemisphere) {
  // Same data, two estimators: the maximum-likelihood (orthogonal distance in raw space)
  // fit and the calibrated-space residual. The latter weights each sample by the local
  // scale of W and is biased when the coverage is one-sided. 1 % noise (0.46 uT) makes
  // the bias visible at this sample size.
  constexpr int kComparisonTrials = 30;
  Scenario scenario = upper_hemisphere();
  scenario.noise_sigma = 1.0;
  scenario.truth = strong_soft_iron().truth;
  double ml = 0.0, calibrated_space = 0.0;
  for (int trial = 0; trial < kComparisonTrials; ++trial) {
    const Simulation simulation = simulate(simulation_options(scenario, trial));
    const FitSummary summary = fit(simulation.raw, FitOptions());
    ASSERT_TRUE(all_finite(summary));
    ml +=
        std::pow(internal::direction_error_deg(simulation.truth, summary.calibration), 2);
    calibrated_space +=
        std::pow(internal::direction_error_deg(simulation.truth,
                                               calibrated_space_fit(simulation.raw)),
                 2);
  }
  ml = std::sqrt(ml / kComparisonTrials);
  calibrated_space = std::sqrt(calibrated_space / kComparisonTrials);
  std::printf("upper hemisphere: ML %.4g deg, calibrated-space %.4g deg RMS (%.2fx)\n",
              ml, calibrated_space, calibrated_space / ml);
  // "Much worse": at least twice the ML error (the issue measured about 6x).
  EXPECT_GT(calibrated_space, 2.0 * ml);
}

#endif  // MAGCAL_ACCURACY_SMOKE_ONLY

#ifdef MAGCAL_ACCURACY_SMOKE_ONLY
// A few trials of each path for the sanitizer stage (not labelled slow).
TEST(AccuracySmoke, EveryScenarioRunsCleanly) {
  for (const Scenario& scenario : {full_sphere(), upper_hemisphere(), strong_soft_iron(),
                                   large_offset(), quantised(), flat(), cap()}) {
    for (int trial = 0; trial < 2; ++trial) {
      const TrialResult result = run_trial(scenario, trial, FitOptions());
      EXPECT_TRUE(all_finite(result.summary)) << scenario.name;
      EXPECT_TRUE(test_support::Recovers(result.simulation.truth,
                                         result.summary.calibration, result.bound))
          << scenario.name;
    }
  }
}

#endif  // MAGCAL_ACCURACY_SMOKE_ONLY

}  // namespace
}  // namespace magcal
