// The gyroscope-aided fit (src/gyro_pairs.h, gyro_fit_cost.h, gyro_fit.h, gyro_choice.h;
// docs/gyroscope.md): the pairs' rotations and their bias Jacobian against exact
// integration, the rows' analytic Jacobian against numeric derivatives, and the fit on
// the simulator's smooth tumble: it recovers the gyroscope's bias, loses nothing where
// the magnitude model is exact, wins in a field that varies over the volume, and is not
// used with gyroscope axes that are not the magnetometer's.
#include "gyro_fit.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "gyro_fit_cost.h"
#include "gyro_pairs.h"
#include "magcal/fit.h"
#include "magcal/simulate.h"
#include "support/inertial_log.h"

namespace magcal {
namespace {

using internal::GyroPair;
using internal::GyroPairOptions;
using internal::GyroPairs;

constexpr double kPi = 3.14159265358979323846;

Eigen::Matrix3d exp_rotation(const Eigen::Vector3d& v) {
  const double angle = v.norm();
  if (angle == 0.0) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(angle, v / angle).toRotationMatrix();
}

double angle_between(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return Eigen::AngleAxisd(a.transpose() * b).angle();
}

std::vector<double> times(Eigen::Index n, double rate_hz) {
  std::vector<double> t(static_cast<std::size_t>(n));
  for (Eigen::Index i = 0; i < n; ++i) t[static_cast<std::size_t>(i)] = i / rate_hz;
  return t;
}

// A smooth rate: each axis a sum of two sines, rad/s.
Eigen::Matrix3Xd smooth_rates(Eigen::Index n, double rate_hz) {
  Eigen::Matrix3Xd w(3, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const double t = i / rate_hz;
    w.col(i) << 0.8 * std::sin(0.7 * t) + 0.2 * std::cos(2.1 * t),
        0.6 * std::cos(0.5 * t + 1.0), 0.9 * std::sin(0.3 * t + 2.0) - 0.3;
  }
  return w;
}

TEST(GyroPairs, AConstantRateTurnsByItsExponential) {
  const Eigen::Index n = 500;
  const Eigen::Vector3d rate(0.3, -0.2, 0.5);
  const Eigen::Matrix3Xd gyro = rate.replicate(1, n);
  const GyroPairs pairs =
      internal::make_gyro_pairs(gyro, times(n, 100.0), Eigen::VectorXd::Ones(n),
                                Eigen::Vector3d::Zero(), GyroPairOptions());
  ASSERT_TRUE(pairs.error.empty()) << pairs.error;
  ASSERT_EQ(pairs.pairs.size(), 400u);  // every sample from which 1 s remains
  for (const GyroPair& pair : pairs.pairs) {
    ASSERT_EQ(pair.j - pair.i, 100);
    // C_j = C_i Exp(w T): a world-fixed vector turns by C_j^T C_i = Exp(w T)^T.
    EXPECT_LT(angle_between(pair.turn, exp_rotation(rate).transpose()), 1e-9);
    EXPECT_DOUBLE_EQ(pair.weight, 1.0);
  }
}

TEST(GyroPairs, TheBiasJacobianPredictsTheReintegration) {
  const Eigen::Index n = 1000;
  const Eigen::Matrix3Xd gyro = smooth_rates(n, 100.0);
  const std::vector<double> t = times(n, 100.0);
  const Eigen::VectorXd ones = Eigen::VectorXd::Ones(n);
  const Eigen::Vector3d beta0(0.01, -0.02, 0.005);
  const Eigen::Vector3d change(2e-3, -1e-3, 3e-3);  // 0.2 deg/s
  const GyroPairs at = internal::make_gyro_pairs(gyro, t, ones, beta0, GyroPairOptions());
  const GyroPairs moved =
      internal::make_gyro_pairs(gyro, t, ones, beta0 + change, GyroPairOptions());
  ASSERT_EQ(at.pairs.size(), moved.pairs.size());
  double worst_first_order = 0.0, worst_zeroth = 0.0;
  for (std::size_t k = 0; k < at.pairs.size(); ++k) {
    const Eigen::Matrix3d predicted =
        exp_rotation(at.pairs[k].bias_jacobian * change) * at.pairs[k].turn;
    worst_first_order =
        std::max(worst_first_order, angle_between(predicted, moved.pairs[k].turn));
    worst_zeroth =
        std::max(worst_zeroth, angle_between(at.pairs[k].turn, moved.pairs[k].turn));
  }
  // The bias moves the 1 s turns by about |change| x 1 s = 4e-3 rad; the first-order
  // form leaves under 2 % of it (the step Jacobians taken as the identity).
  EXPECT_GT(worst_zeroth, 3e-3);
  EXPECT_LT(worst_first_order, 0.02 * worst_zeroth);
}

TEST(GyroPairs, ATimeColumnThatDoesNotIncreaseIsNamed) {
  const Eigen::Index n = 300;
  std::vector<double> t = times(n, 100.0);
  t[50] = t[49];
  const GyroPairs pairs =
      internal::make_gyro_pairs(smooth_rates(n, 100.0), t, Eigen::VectorXd::Ones(n),
                                Eigen::Vector3d::Zero(), GyroPairOptions());
  EXPECT_TRUE(pairs.pairs.empty());
  EXPECT_NE(pairs.error.find("sample 50"), std::string::npos) << pairs.error;
}

TEST(GyroPairs, AMissingReadingOrAGapBreaksTheStretch) {
  const Eigen::Index n = 600;
  Eigen::Matrix3Xd gyro = smooth_rates(n, 100.0);
  gyro.col(150).setConstant(std::numeric_limits<double>::quiet_NaN());
  std::vector<double> t = times(n, 100.0);
  for (Eigen::Index i = 400; i < n; ++i) t[static_cast<std::size_t>(i)] += 0.5;  // a gap
  const GyroPairs pairs = internal::make_gyro_pairs(
      gyro, t, Eigen::VectorXd::Ones(n), Eigen::Vector3d::Zero(), GyroPairOptions());
  ASSERT_TRUE(pairs.error.empty());
  ASSERT_FALSE(pairs.pairs.empty());
  for (const GyroPair& pair : pairs.pairs) {
    EXPECT_FALSE(pair.i <= 150 && pair.j >= 150) << pair.i << " " << pair.j;
    EXPECT_FALSE(pair.i < 400 && pair.j >= 400) << pair.i << " " << pair.j;
  }
}

TEST(GyroFitCost, RotationRowsMatchNumericDerivatives) {
  std::mt19937_64 random(7);
  std::normal_distribution<double> normal;
  const Eigen::Index n = 300;
  Eigen::Matrix3Xd raw(3, n), gyro(3, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    raw.col(i) << 40 * normal(random), 40 * normal(random), 40 * normal(random);
    gyro.col(i) << normal(random), normal(random), normal(random);
  }
  const Eigen::VectorXd ones = Eigen::VectorXd::Ones(n);
  GyroPairOptions pair_options;
  pair_options.pair_seconds = 0.5;
  const Eigen::Vector3d beta0(0.01, 0.02, -0.01);
  const GyroPairs pairs =
      internal::make_gyro_pairs(gyro, times(n, 100.0), ones, beta0, pair_options);
  const Eigen::Ref<const Eigen::Matrix3Xd> raw_ref(raw), gyro_ref(gyro);
  const Eigen::Ref<const Eigen::VectorXd> weights(ones);
  internal::GyroCostInput input;
  input.raw = &raw_ref;
  input.gyro = &gyro_ref;
  input.weights = &weights;
  input.pairs = &pairs.pairs;
  input.beta0 = beta0;
  input.sigma_m = 0.5;
  input.sigma_r = 0.02;
  internal::GyroParameters p;
  p.offset << 3.0, -2.0, 5.0;
  p.upper << 0.021, 0.001, -0.002, 0.019, 0.0005, 0.023;
  p.delay = 0.012;
  p.bias = beta0 + Eigen::Vector3d(0.003, -0.002, 0.004);
  for (std::size_t k = 0; k < pairs.pairs.size(); k += 37) {
    Eigen::Matrix<double, 3, internal::kGyroParameters> analytic;
    internal::rotation_rows(input, pairs.pairs[k], p, &analytic);
    for (int c = 0; c < internal::kGyroParameters; ++c) {
      internal::GyroRow v = p.vector();
      const double step = c < 3 ? 1e-4 : c < 9 ? 1e-8 : c == 9 ? 1e-6 : 1e-6;
      auto at = [&](double shift) {
        internal::GyroRow w = v;
        w(c) += shift;
        internal::GyroParameters q;
        q.offset = w.segment<3>(0);
        q.upper = w.segment<6>(3);
        q.delay = w(9);
        q.bias = w.segment<3>(10);
        return internal::rotation_rows(input, pairs.pairs[k], q, nullptr);
      };
      const Eigen::Vector3d numeric = (at(step) - at(-step)) / (2 * step);
      const double scale = std::max(1.0, numeric.norm());
      // The Exp Jacobians are taken as the identity (gyro_fit_cost.h): at these angles
      // (|w delta| ~ 0.02, |J d| ~ 0.005) their error is below 1 %.
      EXPECT_LT((analytic.col(c) - numeric).norm(), 0.01 * scale)
          << "pair " << k << " parameter " << c << ": " << analytic.col(c).transpose()
          << " vs " << numeric.transpose();
    }
  }
}

// The simulator's smooth tumble with its accelerometer and gyroscope, as a log.
struct Tumble {
  Simulation simulation;
  Samples samples;
};

Tumble smooth_tumble(std::uint64_t seed, double gradient_spread,
                     double mag_delay_s = 0.0) {
  SimulationOptions options;
  options.truth =
      make_distortion(Eigen::Vector3d(20, -35, 50), Eigen::Vector3d(0.85, 1.0, 1.2),
                      Eigen::Vector3d(0.3, -0.2, 0.4), 48.0);
  options.truth.raw_units = options.truth.field_units = "uT";
  options.trajectory = Trajectory::kSmoothTumble;
  options.samples = 6000;
  options.inertial = true;
  options.gradient_spread = gradient_spread;
  options.mag_delay_s = mag_delay_s;
  options.seed = seed;
  Tumble out;
  std::string why;
  EXPECT_TRUE(options.Validate(&why)) << why;
  out.simulation = simulate(options);
  out.samples =
      test_support::inertial_log(out.simulation.raw, out.simulation.accel_mps2,
                                 out.simulation.gyro_radps, out.simulation.time_s);
  return out;
}

// RMS heading difference (deg) between the calibrated and the true field directions under
// the true orientations.
double heading_error_deg(const Tumble& tumble, const Calibration& calibration) {
  const Simulation& s = tumble.simulation;
  double sum = 0.0;
  for (Eigen::Index i = 0; i < s.raw.cols(); ++i) {
    const Eigen::Vector3d estimated = s.orientations[i] * calibration.apply(s.raw.col(i));
    const Eigen::Vector3d truth =
        s.orientations[i] * Eigen::Vector3d(s.directions.col(i));
    const double d = std::remainder(
        std::atan2(estimated.y(), estimated.x()) - std::atan2(truth.y(), truth.x()),
        2 * kPi);
    sum += d * d;
  }
  return 180.0 / kPi * std::sqrt(sum / static_cast<double>(s.raw.cols()));
}

FitOptions without_gyroscope() {
  FitOptions options;
  options.gyroscope.use = false;
  return options;
}

TEST(GyroFit, RecoversTheGyroscopeBias) {
  const Tumble tumble = smooth_tumble(3, 0.0);
  const FitSummary summary = fit(tumble.samples, FitOptions());
  ASSERT_TRUE(summary.ok()) << summary.message;
  ASSERT_TRUE(summary.gyroscope.used) << summary.gyroscope.reason;
  const Eigen::Vector3d truth(0.02, -0.01, 0.015);  // SimulationOptions' default
  EXPECT_LT((summary.gyroscope.bias_radps - truth).norm(), 1e-3)
      << summary.gyroscope.bias_radps.transpose();
}

// The magnetometer's timing against the gyroscope (SimulationOptions::mag_delay_s: its
// sample i holds the field of t_i + delay), within 3 sigma of its own standard error and
// a tenth of a sample period.
TEST(GyroFit, RecoversTheMagnetometersTiming) {
  for (const double delay_s : {0.0, 0.02, -0.0107}) {
    const Tumble tumble = smooth_tumble(5, 0.0, delay_s);
    const FitSummary summary = fit(tumble.samples, FitOptions());
    ASSERT_TRUE(summary.ok()) << summary.message;
    ASSERT_TRUE(summary.gyroscope.used) << summary.gyroscope.reason;
    const FitSummary::Gyroscope& g = summary.gyroscope;
    std::printf("simulated %.1f ms: estimated %.2f ms (sigma %.2f)\n", 1e3 * delay_s,
                g.delay_ms, g.delay_sigma_ms);
    EXPECT_GT(g.delay_sigma_ms, 0.0);
    EXPECT_LE(std::abs(g.delay_ms - 1e3 * delay_s),
              std::max(3.0 * g.delay_sigma_ms, 1.0));
  }
}

// Over 5 seeds: with an exact magnitude model the gyroscope-aided fit is no worse than
// the magnitude-only maximum likelihood (within 10 %); in a 3 % field gradient it is
// better by a tenth or more (measured: 0.78 against 0.94 deg; the sensor moves through
// the gradient within a pair as well, 0.1 m at the lever arm, so the rotation rows see
// part of it).
TEST(GyroFit, LosesNothingOnAnExactModelAndWinsInAGradient) {
  for (const double gradient : {0.0, 0.03}) {
    double with_sum = 0.0, alone_sum = 0.0;
    for (std::uint64_t seed = 1; seed <= 5; ++seed) {
      const Tumble tumble = smooth_tumble(seed, gradient);
      const FitSummary with = fit(tumble.samples, FitOptions());
      const FitSummary alone = fit(tumble.samples, without_gyroscope());
      ASSERT_TRUE(with.ok()) << with.message;
      ASSERT_TRUE(alone.ok()) << alone.message;
      EXPECT_TRUE(with.gyroscope.used) << with.gyroscope.reason;
      with_sum += heading_error_deg(tumble, with.calibration);
      alone_sum += heading_error_deg(tumble, alone.calibration);
    }
    std::printf(
        "gradient %.2f: gyroscope-aided %.3f deg, magnitude-only %.3f (mean of 5)\n",
        gradient, with_sum / 5, alone_sum / 5);
    if (gradient == 0.0) {
      EXPECT_LE(with_sum, 1.10 * alone_sum);
    } else {
      EXPECT_LE(with_sum, 0.90 * alone_sum);
    }
  }
}

TEST(GyroChoice, GyroscopeAxesThatAreNotTheMagnetometersAreNotUsed) {
  Tumble tumble = smooth_tumble(2, 0.0);
  tumble.samples.gyro.row(0).swap(tumble.samples.gyro.row(1));  // x <-> y
  tumble.samples.gyro.row(2) *= -1.0;
  const FitSummary with = fit(tumble.samples, FitOptions());
  const FitSummary alone = fit(tumble.samples, without_gyroscope());
  ASSERT_TRUE(with.ok()) << with.message;
  EXPECT_TRUE(with.gyroscope.attempted);
  EXPECT_FALSE(with.gyroscope.used);
  EXPECT_NE(with.gyroscope.reason.find("not used"), std::string::npos);
  EXPECT_NE(with.gyroscope.reason.find("axes"), std::string::npos)
      << with.gyroscope.reason;
  EXPECT_TRUE(with.calibration.soft_iron.isApprox(alone.calibration.soft_iron));
  std::printf("%s\n", with.gyroscope.reason.c_str());
}

TEST(GyroChoice, SaysWhyWithoutATimeColumnOrAUnit) {
  Tumble tumble = smooth_tumble(4, 0.0);
  Samples no_time = tumble.samples;
  no_time.time_s.clear();
  const FitSummary a = fit(no_time, FitOptions());
  EXPECT_FALSE(a.gyroscope.used);
  EXPECT_NE(a.gyroscope.reason.find("no time column"), std::string::npos)
      << a.gyroscope.reason;
  Samples no_unit = tumble.samples;
  no_unit.gyro_units = "";
  const FitSummary b = fit(no_unit, FitOptions());
  EXPECT_FALSE(b.gyroscope.used);
  EXPECT_NE(b.gyroscope.reason.find("unit is not known"), std::string::npos)
      << b.gyroscope.reason;
  const FitSummary off = fit(tumble.samples, without_gyroscope());
  EXPECT_FALSE(off.gyroscope.attempted);
}

}  // namespace
}  // namespace magcal
