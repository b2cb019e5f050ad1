#include "magcal/fit.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <random>
#include <string>

#include "magcal/simulate.h"
#include "uncertainty.h"

namespace magcal {
namespace {

constexpr std::uint32_t kSeed = 7;
constexpr double kField = 48.0;  // uT

// Full-sphere samples of m = b + M u + noise.
Eigen::Matrix3Xd sphere_samples(const Eigen::Vector3d& offset,
                                const Eigen::Matrix3d& shape, double sigma, int n,
                                std::uint32_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal;
  Eigen::Matrix3Xd raw(3, n);
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d u =
        Eigen::Vector3d(normal(rng), normal(rng), normal(rng)).normalized();
    raw.col(i) = offset + shape * u +
                 sigma * Eigen::Vector3d(normal(rng), normal(rng), normal(rng));
  }
  return raw;
}

Eigen::Matrix3d example_shape() {
  Eigen::Matrix3d shape;
  shape << 1.1, 0.05, -0.02, 0.05, 0.95, 0.03, -0.02, 0.03, 0.9;
  return kField * shape;
}

TEST(FitOptions, Validate) {
  FitOptions options;
  std::string error;
  EXPECT_TRUE(options.Validate(&error)) << error;
  options.field_strength = -1.0;
  EXPECT_FALSE(options.Validate(&error));
  EXPECT_NE(error.find("field_strength"), std::string::npos);
  options = FitOptions();
  options.max_heading_error_deg = 0.0;
  EXPECT_FALSE(options.Validate(&error));
  options = FitOptions();
  options.min_samples = 3;
  EXPECT_FALSE(options.Validate(&error));
  options = FitOptions();
  options.min_coverage = 1.5;
  EXPECT_FALSE(options.Validate(&error));
  options = FitOptions();
  options.max_iterations = 0;
  EXPECT_FALSE(options.Validate(&error));
  options = FitOptions();
  options.loss_scale = std::nan("");
  EXPECT_FALSE(options.Validate(&error));
}

TEST(FitNames, RoundTrip) {
  for (Model model :
       {Model::kSphere, Model::kDiagonal, Model::kSymmetric, Model::kAuto}) {
    Model parsed = Model::kAuto;
    ASSERT_TRUE(parse_model(to_string(model), &parsed));
    EXPECT_EQ(parsed, model);
  }
  for (Loss loss : {Loss::kNone, Loss::kHuber, Loss::kCauchy}) {
    Loss parsed = Loss::kNone;
    ASSERT_TRUE(parse_loss(to_string(loss), &parsed));
    EXPECT_EQ(parsed, loss);
  }
  Model model;
  Loss loss;
  EXPECT_FALSE(parse_model("ellipse", &model));
  EXPECT_FALSE(parse_loss("", &loss));
}

TEST(Fit, InvalidOptionsIsAStatus) {
  FitOptions options;
  options.max_iterations = -5;
  const FitSummary summary =
      fit(sphere_samples({0, 0, 0}, example_shape(), 0.1, 100, kSeed), options);
  EXPECT_EQ(summary.status, FitStatus::kInvalidOptions);
  EXPECT_NE(summary.message.find("max_iterations"), std::string::npos);
}

TEST(Fit, TooFewSamples) {
  const FitSummary summary =
      fit(sphere_samples({0, 0, 0}, example_shape(), 0.1, 9, kSeed), FitOptions());
  EXPECT_EQ(summary.status, FitStatus::kTooFewSamples);
  EXPECT_FALSE(summary.ok());
}

TEST(Fit, NormalisesToUnitDeterminantWithoutField) {
  const Eigen::Vector3d offset(-14.0, 0.4, -74.6);
  const FitSummary summary =
      fit(sphere_samples(offset, example_shape(), 0.0, 500, kSeed), FitOptions());
  ASSERT_TRUE(summary.ok()) << summary.message;
  EXPECT_NEAR(summary.calibration.soft_iron.determinant(), 1.0, 1e-12);
  EXPECT_NEAR(summary.calibration.field_strength,
              std::cbrt(example_shape().determinant()), 1e-9 * kField);
  EXPECT_LT((summary.calibration.offset - offset).norm(), 1e-9 * kField);
  EXPECT_LT(summary.rms_after, 1e-9 * kField);
  EXPECT_GT(summary.rms_before, 1.0);
}

TEST(Fit, FieldGivenScalesW) {
  const Eigen::Vector3d offset(5.0, 6.0, -7.0);
  FitOptions options;
  options.field_strength = 48.5;
  const FitSummary summary =
      fit(sphere_samples(offset, example_shape(), 0.0, 500, kSeed), options);
  ASSERT_TRUE(summary.ok()) << summary.message;
  EXPECT_DOUBLE_EQ(summary.calibration.field_strength, 48.5);
  const Eigen::Matrix3d expected = 48.5 * example_shape().inverse();
  EXPECT_LT((summary.calibration.soft_iron - expected).norm(), 1e-9);
}

TEST(Fit, NoiseCloudIsRefused) {
  // Gaussian noise around the origin: scatter is isotropic but nothing lies on an
  // ellipsoid.
  std::mt19937_64 rng(kSeed);
  std::normal_distribution<double> normal;
  Eigen::Matrix3Xd raw(3, 2000);
  for (int i = 0; i < raw.cols(); ++i)
    raw.col(i) << normal(rng), normal(rng), normal(rng);
  const FitSummary summary = fit(raw, FitOptions());
  EXPECT_FALSE(summary.ok());
  EXPECT_TRUE(summary.status == FitStatus::kDegenerate ||
              summary.status == FitStatus::kNotEllipsoid)
      << to_string(summary.status) << ": " << summary.message;
}

TEST(Fit, BriefReportMentionsStatusAndRms) {
  const FitSummary summary =
      fit(sphere_samples({1, 2, 3}, example_shape(), 0.2, 500, kSeed), FitOptions());
  const std::string report = summary.BriefReport();
  EXPECT_NE(report.find("status: ok"), std::string::npos) << report;
  EXPECT_NE(report.find("RMS"), std::string::npos) << report;
}

// The gyroscope-aided fit's line, when it was attempted (FitSummary::Gyroscope).
TEST(Fit, BriefReportHasTheGyroscopeLineWhenAttempted) {
  FitSummary summary;
  EXPECT_EQ(summary.BriefReport().find("gyroscope"), std::string::npos);
  summary.gyroscope.attempted = true;
  summary.gyroscope.status = "too few pairs";
  summary.gyroscope.reason = "not used: 3 pairs, at least 100 needed";
  summary.gyroscope.pairs = 3;
  summary.gyroscope.bias_radps = Eigen::Vector3d(0.01, -0.02, 0.005);
  const std::string report = summary.BriefReport();
  EXPECT_NE(report.find("gyroscope-aided fit: too few pairs, 3 pairs, delay 0 ms (sigma "
                        "0), bias (0.01, -0.02, 0.005) rad/s, pair residual 0 %, shift 0 "
                        "deg (limit 0): not used: 3 pairs, at least 100 needed\n"),
            std::string::npos)
      << report;
}

TEST(Fit, ReportsOutlierBursts) {
  SimulationOptions options;
  options.truth = thesis_truth();
  options.samples = 5000;
  options.outlier_fraction = 0.02;
  options.seed = kSeed;
  const Simulation simulation = simulate(options);
  const FitSummary summary = fit(simulation.raw, FitOptions());
  ASSERT_TRUE(summary.ok()) << summary.message;
  // Bursts of field size are many sigma away; a few of them land near the surface by
  // chance (a disturbance of radius F added to a point on a sphere of radius F), so
  // require most, not all, to be flagged, and nearly no clean sample (P(|z|>4) = 6e-5).
  int flagged_bursts = 0, false_alarms = 0;
  for (std::int64_t index : summary.outlier_indices) {
    if (simulation.outlier[static_cast<std::size_t>(index)]) {
      ++flagged_bursts;
    } else {
      ++false_alarms;
    }
  }
  EXPECT_GT(flagged_bursts, 0.8 * 0.02 * 5000);
  EXPECT_LE(false_alarms, 3);
  // The noise estimate ignores the bursts: sigma = sqrt(0.3^2 + 0.15^2 / 12) = 0.303.
  EXPECT_NEAR(summary.noise_sigma, 0.303, 0.03);
  EXPECT_GT(summary.loss_scale, 0.0);
}

TEST(Fit, AutoChoosesTheModelTheDataNeed) {
  SimulationOptions options;
  options.samples = 3000;
  options.seed = kSeed;
  // A rotated ellipsoid needs the symmetric model.
  options.truth = thesis_truth();
  FitOptions fit_options;
  fit_options.model = Model::kAuto;
  FitSummary summary = fit(simulate(options).raw, fit_options);
  ASSERT_TRUE(summary.ok()) << summary.message;
  EXPECT_EQ(summary.model, Model::kSymmetric) << summary.model_reason;
  EXPECT_NE(summary.model_reason.find("BIC"), std::string::npos);
  // Hard iron only: the sphere wins (the extra parameters do not pay for ln N each).
  options.truth =
      make_distortion({10.0, -20.0, 5.0}, {1.0, 1.0, 1.0}, {0.0, 0.0, 0.0}, 48.0);
  summary = fit(simulate(options).raw, fit_options);
  ASSERT_TRUE(summary.ok()) << summary.message;
  EXPECT_EQ(summary.model, Model::kSphere) << summary.model_reason;
}

TEST(Fit, RefinementConvergesAndReportsTheSolver) {
  SimulationOptions options;
  options.truth = thesis_truth();
  options.samples = 2000;
  const FitSummary summary = fit(simulate(options).raw, FitOptions());
  ASSERT_TRUE(summary.ok()) << summary.message;
  EXPECT_EQ(summary.termination, "CONVERGENCE");
  EXPECT_GT(summary.iterations, 0);
  EXPECT_NE(summary.solver_report.find("Ceres"), std::string::npos);
  // After calibration |h| spreads by about the noise (0.3 uT); before, by the distortion.
  EXPECT_LT(summary.rms_after, 0.5);
  EXPECT_GT(summary.rms_before, 5.0 * summary.rms_after);
}

TEST(Fit, FillsUncertaintyAndCoverage) {
  SimulationOptions options;
  options.truth = thesis_truth();
  options.samples = 3000;
  const FitSummary summary = fit(simulate(options).raw, FitOptions());
  ASSERT_TRUE(summary.ok()) << summary.message;
  EXPECT_TRUE(summary.covariance.allFinite());
  // Offset variances ~ 3 sigma^2 / N = 9e-5 uT^2 on a full sphere; all positive.
  for (int k = 0; k < 3; ++k) {
    EXPECT_GT(summary.covariance(k, k), 0.0);
    EXPECT_LT(summary.covariance(k, k), 1e-3);
  }
  EXPECT_GT(summary.predicted_heading_error_deg, 0.0);
  EXPECT_LT(summary.predicted_heading_error_deg, 0.1);
  EXPECT_GT(summary.coverage.fraction, 0.9);
  EXPECT_NE(summary.BriefReport().find("predicted heading error"), std::string::npos);
}

// The 120 degree cap of issue 12's stability suite: 800 samples with 2 % noise. The
// prediction over every attitude is 3.7-5.4 deg in 20 draws (the whole sphere: no
// accelerometer or sweep axis says the device is used at the cap's attitudes only), so
// it is refused, with the hint to rotate.
Simulation noisy_cap(std::uint64_t seed) {
  SimulationOptions options;
  options.truth = thesis_truth();
  options.trajectory = Trajectory::kCap;
  options.cap_half_angle_deg = 60.0;  // a 120 degree cap
  options.samples = 800;
  options.noise_sigma = 0.02 * options.truth.field_strength;
  options.seed = seed;
  return simulate(options);
}

TEST(Fit, RefusesACapWithAHint) {
  const FitSummary summary = fit(noisy_cap(kSeed).raw, FitOptions());
  EXPECT_FALSE(summary.ok());
  EXPECT_TRUE(summary.status == FitStatus::kHeadingErrorTooLarge ||
              summary.status == FitStatus::kIllConditioned)
      << to_string(summary.status) << ": " << summary.message;
  EXPECT_NE(summary.message.find("rotate"), std::string::npos) << summary.message;
}

// With 3000 samples and the AK8963's 0.3 uT the same cap pins the calibration down: the
// fit is stable (20 draws: RMS direction error 0.53 deg against 0.50 predicted), so the
// verdict follows the predicted heading error (0.67-0.77 deg over every attitude, below
// the default 1 deg) and no longer the 35 % coverage.
TEST(Fit, AcceptsALowNoiseCapItPinsDown) {
  double actual = 0.0, predicted = 0.0;
  constexpr int kDraws = 10;
  for (int seed = 1; seed <= kDraws; ++seed) {
    SimulationOptions options;
    options.truth = thesis_truth();
    options.trajectory = Trajectory::kCap;
    options.cap_half_angle_deg = 60.0;
    options.samples = 3000;
    options.seed = static_cast<std::uint64_t>(seed);
    const Simulation simulation = simulate(options);
    const FitSummary summary = fit(simulation.raw, FitOptions());
    ASSERT_TRUE(summary.ok()) << summary.message;
    EXPECT_LT(summary.coverage.fraction, 0.5);
    const double error =
        internal::direction_error_deg(simulation.truth, summary.calibration);
    actual += error * error;
    predicted +=
        summary.predicted_direction_error_deg * summary.predicted_direction_error_deg;
  }
  // A 10-draw RMS of a ~9 degree-of-freedom chi error: relative sd ~8 %.
  EXPECT_GT(std::sqrt(actual / predicted), 0.7);
  EXPECT_LT(std::sqrt(actual / predicted), 1.4);
}

TEST(Fit, AutoFallsBackWhenTheFullMatrixIsNotPinnedDown) {
  // A flat yaw-only sweep cannot pin down the symmetric model; a pure hard-iron truth
  // lets the sphere model through.
  SimulationOptions options;
  options.truth =
      make_distortion({10.0, -20.0, 5.0}, {1.0, 1.0, 1.0}, {0.0, 0.0, 0.0}, 48.0);
  options.trajectory = Trajectory::kYawOnly;
  options.max_tilt_deg = 20.0;
  options.samples = 3000;
  FitOptions fit_options;
  fit_options.model = Model::kSymmetric;
  const FitSummary symmetric = fit(simulate(options).raw, fit_options);
  fit_options.model = Model::kAuto;
  const FitSummary automatic = fit(simulate(options).raw, fit_options);
  EXPECT_GT(symmetric.predicted_heading_error_deg, automatic.predicted_heading_error_deg);
  EXPECT_NE(automatic.model, Model::kSymmetric) << automatic.model_reason;
}

// The restricted models' lack of fit (FitSummary::model_error_deg). `rotated` gives a
// soft iron with rotated axes (neither sphere nor diagonal holds); otherwise the truth is
// exactly of `model`'s form.
struct RestrictedTrials {
  double rms_actual = 0.0, rms_predicted = 0.0;
  int fitted = 0;
};
RestrictedTrials run_restricted(Model model, bool rotated, int trials) {
  RestrictedTrials out;
  for (int seed = 1; seed <= trials; ++seed) {
    SimulationOptions options;
    const Eigen::Vector3d axes = rotated ? Eigen::Vector3d(1.06, 0.97, 0.94)
                                 : model == Model::kSphere
                                     ? Eigen::Vector3d(1, 1, 1)
                                     : Eigen::Vector3d(1.1, 0.95, 0.9);
    const Eigen::Vector3d rotation =
        rotated ? Eigen::Vector3d(0.2, 0.1, -0.15) : Eigen::Vector3d::Zero();
    options.truth = make_distortion({-14.0, 0.4, -74.0}, axes, rotation, kField);
    options.trajectory = Trajectory::kTumble;
    options.samples = 3000;
    options.seed = static_cast<std::uint64_t>(seed);
    const Simulation simulation = simulate(options);
    FitOptions fit_options;
    fit_options.model = model;
    fit_options.max_heading_error_deg = 90.0;  // measure, do not refuse
    const FitSummary s = fit(simulation.raw, fit_options);
    if (!s.ok()) continue;
    const double actual = internal::direction_error_deg(simulation.truth, s.calibration);
    out.rms_actual += actual * actual;
    out.rms_predicted +=
        s.predicted_direction_error_deg * s.predicted_direction_error_deg;
    ++out.fitted;
  }
  out.rms_actual = std::sqrt(out.rms_actual / out.fitted);
  out.rms_predicted = std::sqrt(out.rms_predicted / out.fitted);
  return out;
}

TEST(Fit, RestrictedModelPredictsItsModelError) {
  // Rotated soft iron: the diagonal model is off by about 0.7 deg, the sphere by 2.3, far
  // above the noise (0.02): the prediction must carry the model error, which the
  // parameter covariance alone cannot see. 10 trials; the model error is the same in
  // each, so the RMS prediction matches the RMS error to the noise part (~3 %).
  for (Model model : {Model::kSphere, Model::kDiagonal}) {
    const RestrictedTrials t = run_restricted(model, true, 10);
    ASSERT_EQ(t.fitted, 10) << to_string(model);
    EXPECT_GT(t.rms_actual, 0.5) << to_string(model);
    EXPECT_NEAR(t.rms_predicted / t.rms_actual, 1.0, 0.05) << to_string(model);
  }
  // Refused with a 1 deg limit (the diagonal model's prediction is 1.6 deg over every
  // attitude), naming the cause.
  SimulationOptions options;
  options.truth = thesis_truth();
  FitOptions fit_options;
  fit_options.model = Model::kDiagonal;
  fit_options.max_heading_error_deg = 1.0;
  const FitSummary s = fit(simulate(options).raw, fit_options);
  EXPECT_EQ(s.status, FitStatus::kHeadingErrorTooLarge) << s.message;
  EXPECT_NE(s.message.find("cannot represent this distortion"), std::string::npos)
      << s.message;
}

TEST(Fit, RestrictedModelThatHoldsIsNotPenalisedMuch) {
  // The truth is of the model's form: the model-error estimate is noise, and only its
  // positive part counts, so the prediction is conservative: 30 trials measured
  // actual / predicted 0.85 (sphere) and 0.91 (diagonal). Bounds: the RMS over 30 trials
  // of a ~3-degree-of-freedom chi error has a relative sd of about 7.5 %; 0.7 and 1.15
  // are 2 sd beyond the measured ratios.
  for (Model model : {Model::kSphere, Model::kDiagonal}) {
    const RestrictedTrials t = run_restricted(model, false, 30);
    ASSERT_EQ(t.fitted, 30) << to_string(model);
    EXPECT_GT(t.rms_actual / t.rms_predicted, 0.7) << to_string(model);
    EXPECT_LT(t.rms_actual / t.rms_predicted, 1.15) << to_string(model);
  }
}

// Policy in the options.

TEST(FitOptions, ValidateNamesTheNestedOptions) {
  std::string error;
  FitOptions options;
  options.robust.outlier_sigmas = 0.0;
  EXPECT_FALSE(options.Validate(&error));
  EXPECT_NE(error.find("robust.outlier_sigmas"), std::string::npos) << error;
  options = FitOptions();
  options.robust.outlier_tail_probability = 1.0;
  EXPECT_FALSE(options.Validate(&error));
  EXPECT_NE(error.find("robust.outlier_tail_probability"), std::string::npos) << error;
  options = FitOptions();
  options.robust.min_clipped_samples = 0;
  EXPECT_FALSE(options.Validate(&error));
  EXPECT_NE(error.find("robust.min_clipped_samples"), std::string::npos) << error;
  options = FitOptions();
  options.coverage.cells = 0;
  EXPECT_FALSE(options.Validate(&error));
  EXPECT_NE(error.find("coverage"), std::string::npos) << error;
  options = FitOptions();
  options.num_threads = 0;
  EXPECT_FALSE(options.Validate(&error));
  EXPECT_NE(error.find("num_threads"), std::string::npos) << error;
  EXPECT_GE(FitOptions().num_threads, 1);
}

TEST(Fit, UsesTheCoverageOptions) {
  FitOptions options;
  options.coverage.cells = 50;
  const FitSummary s =
      fit(sphere_samples(Eigen::Vector3d(5, -3, 2), example_shape(), 0.3, 3000, kSeed),
          options);
  ASSERT_TRUE(s.ok()) << s.message;
  EXPECT_EQ(s.coverage.cells, 50);
  EXPECT_EQ(s.coverage.counts.size(), 50u);
}

TEST(Fit, OneThreadGivesTheSameFit) {
  // Only the order of the residual sums differs: the same optimum to round-off, far
  // below the noise (the offset's sd here is about 0.3 / sqrt(3000) = 0.005 uT).
  const Eigen::Matrix3Xd raw =
      sphere_samples(Eigen::Vector3d(5, -3, 2), example_shape(), 0.3, 3000, kSeed);
  FitOptions options;
  options.num_threads = 1;
  const FitSummary one = fit(raw, options);
  options.num_threads = 4;
  const FitSummary four = fit(raw, options);
  ASSERT_TRUE(one.ok() && four.ok()) << one.message << four.message;
  EXPECT_LT((one.calibration.offset - four.calibration.offset).norm(), 1e-6);
}

TEST(Fit, CalibrationCarriesTheUnits) {
  const Eigen::Matrix3Xd raw =
      sphere_samples(Eigen::Vector3d(5, -3, 2), example_shape(), 0.3, 3000, kSeed);
  FitOptions options;
  options.raw_units = "counts";
  options.field_units = "uT";
  FitSummary s = fit(raw, options);
  ASSERT_TRUE(s.ok()) << s.message;
  // No field strength: det W = 1, the calibrated values stay in the raw units.
  EXPECT_EQ(s.calibration.raw_units, "counts");
  EXPECT_EQ(s.calibration.field_units, "counts");
  options.field_strength = kField;
  s = fit(raw, options);
  ASSERT_TRUE(s.ok()) << s.message;
  EXPECT_EQ(s.calibration.raw_units, "counts");
  EXPECT_EQ(s.calibration.field_units, "uT");
}

TEST(Fit, WarnReportsWhatRefuseRefuses) {
  // The noisy 120 degree cap: refused by default for its predicted heading error
  // (RefusesACapWithAHint); with kWarn the same fit is returned as usable, its figures
  // and the sentences kept.
  const Eigen::Matrix3Xd raw = noisy_cap(kSeed).raw;
  FitOptions options;
  const FitSummary refused = fit(raw, options);
  ASSERT_FALSE(refused.ok());
  EXPECT_TRUE(refused.warnings.empty());
  options.on_poor_quality = OnPoorQuality::kWarn;
  const FitSummary warned = fit(raw, options);
  ASSERT_TRUE(warned.ok()) << warned.message;
  ASSERT_FALSE(warned.warnings.empty());
  EXPECT_EQ(warned.warnings.front(), refused.message);
  EXPECT_NE(warned.message.find("warning: "), std::string::npos) << warned.message;
  EXPECT_NE(warned.BriefReport().find("warning: "), std::string::npos);
  EXPECT_EQ(warned.calibration.offset, refused.calibration.offset);
  EXPECT_EQ(warned.predicted_heading_error_deg, refused.predicted_heading_error_deg);
  std::string invalid;
  EXPECT_TRUE(warned.calibration.Validate(&invalid)) << invalid;
}

TEST(Fit, WarnKeepsRefusingInvalidData) {
  // A noise cloud (NoiseCloudIsRefused) is not a calibration however its quality is
  // judged.
  std::mt19937_64 rng(kSeed);
  std::normal_distribution<double> normal;
  Eigen::Matrix3Xd raw(3, 2000);
  for (int i = 0; i < raw.cols(); ++i)
    raw.col(i) << normal(rng), normal(rng), normal(rng);
  FitOptions options;
  options.on_poor_quality = OnPoorQuality::kWarn;
  const FitSummary s = fit(raw, options);
  EXPECT_TRUE(s.status == FitStatus::kDegenerate || s.status == FitStatus::kNotEllipsoid)
      << to_string(s.status) << ": " << s.message;
  EXPECT_TRUE(s.warnings.empty());
}

TEST(Fit, WarnListsTheHeadingErrorToo) {
  const Eigen::Matrix3Xd raw =
      sphere_samples(Eigen::Vector3d(5, -3, 2), example_shape(), 0.3, 3000, kSeed);
  FitOptions options;
  options.max_heading_error_deg = 1e-4;
  ASSERT_EQ(fit(raw, options).status, FitStatus::kHeadingErrorTooLarge);
  options.on_poor_quality = OnPoorQuality::kWarn;
  const FitSummary s = fit(raw, options);
  ASSERT_TRUE(s.ok()) << s.message;
  ASSERT_EQ(s.warnings.size(), 1u);
  EXPECT_NE(s.warnings.front().find("predicted heading error"), std::string::npos);
}

}  // namespace
}  // namespace magcal
