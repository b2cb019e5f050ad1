// Issue 12's stability suite: 20 draws of one motion get one verdict at least 19 times,
// and over the accepted draws the median of the measured over the predicted heading
// error lies in [0.5, 2]; the robust start accepts every one of 100 draws with 2 %
// outliers, within 1.25x of the clean fit's heading error.
//
// The measured heading error is the one the calibration adds under the true attitudes
// of the log (simulate.h): the heading of R C.apply(m) against that of R truth.apply(m)
// for the same noisy m (the sensor's own noise is not the calibration's),
// over the samples that are not outlier bursts.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "magcal/fit.h"
#include "magcal/simulate.h"

namespace magcal {
namespace {

constexpr double kPi = 3.14159265358979323846;

// The heading error (deg RMS) `estimate` adds over the simulation's own attitudes (world
// x north, y west, z up: heading = atan2(-y, x)).
double heading_error_deg(const Simulation& simulation, const Eigen::Matrix3Xd& raw,
                         const Calibration& estimate) {
  double sum = 0.0;
  int count = 0;
  for (Eigen::Index i = 0; i < raw.cols(); ++i) {
    if (simulation.outlier[static_cast<std::size_t>(i)]) continue;  // not the field's
    ++count;
    const Eigen::Quaterniond& q = simulation.orientations[static_cast<std::size_t>(i)];
    const Eigen::Vector3d a = q * estimate.apply(raw.col(i));
    const Eigen::Vector3d b = q * simulation.truth.apply(raw.col(i));
    double d = std::atan2(-a.y(), a.x()) - std::atan2(-b.y(), b.x());
    d = std::remainder(d, 2.0 * kPi);
    sum += d * d;
  }
  return std::sqrt(sum / count) * 180.0 / kPi;
}

double median(std::vector<double> values) {
  std::sort(values.begin(), values.end());
  const std::size_t n = values.size();
  return n % 2 == 1 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
}

struct Verdicts {
  int accepted = 0;
  int refused = 0;
  std::vector<double> ratios;  // measured / predicted, accepted draws
};

// 20 draws of 800 samples with 2 % noise.
Verdicts run(SimulationOptions options, const FitOptions& fit_options = FitOptions()) {
  options.samples = 800;
  options.noise_sigma = 0.02 * options.truth.field_strength;
  Verdicts verdicts;
  for (int draw = 1; draw <= 20; ++draw) {
    options.seed = static_cast<std::uint64_t>(draw);
    const Simulation simulation = simulate(options);
    const FitSummary summary = fit(simulation.raw, fit_options);
    if (!summary.ok()) {
      ++verdicts.refused;
      continue;
    }
    ++verdicts.accepted;
    verdicts.ratios.push_back(
        heading_error_deg(simulation, simulation.raw, summary.calibration) /
        summary.predicted_heading_error_deg);
  }
  return verdicts;
}

void expect_honest(const Verdicts& verdicts) {
  ASSERT_FALSE(verdicts.ratios.empty());
  const double ratio = median(verdicts.ratios);
  std::printf("accepted %d, refused %d, median measured / predicted %.2f\n",
              verdicts.accepted, verdicts.refused, ratio);
  EXPECT_GE(ratio, 0.5);
  EXPECT_LE(ratio, 2.0);
}

SimulationOptions motion(Trajectory trajectory) {
  SimulationOptions options;
  options.truth = thesis_truth();
  options.trajectory = trajectory;
  return options;
}

TEST(VerdictStability, FlatSweepIsAccepted) {
  // The vehicle's case: yaw all round within +-20 deg of level, inclination 40 deg.
  // The 50 % coverage gate refused 13 of 20 of these draws (42-43 % coverage).
  SimulationOptions options = motion(Trajectory::kYawOnly);
  options.max_tilt_deg = 20.0;
  options.inclination_deg = 40.0;
  const Verdicts verdicts = run(options);
  EXPECT_GE(verdicts.accepted, 19);
  expect_honest(verdicts);
}

TEST(VerdictStability, FlatSweepAtInclination60IsAcceptedWhenUsedLevel) {
  // At inclination 60 deg (mid-latitude Europe) the field comes within a few degrees of
  // the yaw axis at +-20 deg of pitch and roll: the directions fill a cone about it, like
  // a cap, and without an accelerometer the verdict is over every attitude. A vehicle's
  // user says how it is used (--attitudes level).
  SimulationOptions options = motion(Trajectory::kYawOnly);
  options.max_tilt_deg = 20.0;
  options.inclination_deg = 60.0;
  options.seed = 1;
  options.samples = 800;
  options.noise_sigma = 0.02 * options.truth.field_strength;
  const FitSummary automatic = fit(simulate(options).raw, FitOptions());
  EXPECT_FALSE(automatic.ok());
  EXPECT_TRUE(automatic.level_sweep_possible);
  EXPECT_NE(automatic.message.find("give --attitudes level"), std::string::npos)
      << automatic.message;
  FitOptions level;
  level.attitudes = AttitudesOfUse::kLevel;
  const Verdicts verdicts = run(options, level);
  EXPECT_GE(verdicts.accepted, 19);
  expect_honest(verdicts);
}

TEST(VerdictStability, SparseSphereIsNotTakenForASweep) {
  // A full sphere of few samples can leave a 15-degree hole about some axis and still
  // visit every sector of azimuth about it. It is not a band (its directions spread as
  // much along that axis as across it): the verdict is over every attitude, and a
  // refusal does not suggest --attitudes level. Before the band had to be flat, 10 of
  // these 40 draws of 80 and 200 samples were judged over a sweep (and draw 1 of 40
  // samples was accepted at 1.5 deg over the sweep, 2.3 deg over every attitude), and 30
  // refusals suggested --attitudes level. Below 100 samples a sphere's start can be as
  // flat as a sweep's (0.52-0.68 at 40), so there kAuto takes no band at all (5 of the
  // 20 draws of 40 were still judged over a sweep with the flatness test alone); the
  // level hint may then be given, since a short vehicle log looks the same.
  SimulationOptions options = motion(Trajectory::kTumble);
  int sweeps = 0, hints = 0;
  for (const int samples : {40, 80, 200}) {
    for (int draw = 1; draw <= 20; ++draw) {
      options.samples = samples;
      options.noise_sigma = 0.05 * options.truth.field_strength;
      options.seed = static_cast<std::uint64_t>(draw);
      const FitSummary summary = fit(simulate(options).raw, FitOptions());
      const bool sweep = summary.heading_envelope != FitSummary::HeadingEnvelope::kSphere;
      const bool hint = samples >= 80 && summary.level_sweep_possible;
      sweeps += sweep;
      hints += hint;
      if (sweep || hint) {
        std::printf("%d samples, draw %d: over %s, level hint %d, coverage %.0f %%\n",
                    samples, draw, to_string(summary.heading_envelope),
                    summary.level_sweep_possible, 100.0 * summary.coverage.fraction);
      }
    }
  }
  EXPECT_EQ(sweeps, 0);
  EXPECT_EQ(hints, 0);
}

TEST(VerdictStability, UpperHemisphereIsAccepted) {
  const Verdicts verdicts = run(motion(Trajectory::kUpperHemisphere));
  EXPECT_GE(verdicts.accepted, 19);
  expect_honest(verdicts);
}

TEST(VerdictStability, SphereWithOutliersIsAccepted) {
  SimulationOptions options = motion(Trajectory::kTumble);
  options.outlier_fraction = 0.02;
  const Verdicts verdicts = run(options);
  EXPECT_GE(verdicts.accepted, 19);
  expect_honest(verdicts);
}

TEST(VerdictStability, CapIsRefused) {
  SimulationOptions options = motion(Trajectory::kCap);
  options.cap_half_angle_deg = 60.0;  // 120 degrees
  const Verdicts verdicts = run(options);
  EXPECT_GE(verdicts.refused, 19);
}

TEST(RobustStart, OutliersInsideTheCloudDoNotBreakTheStart) {
  // A full sphere, 800 samples, 2 % field-size outlier bursts (16 samples): every draw
  // is accepted, and the RMS heading error over the draws stays within 1.25x of the
  // clean fit's on the same draws. The former start (one retry without far samples)
  // refused 7 of 20 of these draws as "not an ellipsoid".
  SimulationOptions options = motion(Trajectory::kTumble);
  options.samples = 800;
  options.noise_sigma = 0.02 * options.truth.field_strength;
  double dirty = 0.0, clean = 0.0;
  int accepted = 0;
  constexpr int kDraws = 100;
  for (int draw = 1; draw <= kDraws; ++draw) {
    options.seed = static_cast<std::uint64_t>(draw);
    options.outlier_fraction = 0.0;
    const Simulation clean_log = simulate(options);
    options.outlier_fraction = 0.02;
    const Simulation dirty_log = simulate(options);
    const FitSummary clean_fit = fit(clean_log.raw, FitOptions());
    const FitSummary dirty_fit = fit(dirty_log.raw, FitOptions());
    ASSERT_TRUE(clean_fit.ok()) << "draw " << draw << ": " << clean_fit.message;
    EXPECT_TRUE(dirty_fit.ok()) << "draw " << draw << ": " << dirty_fit.message;
    if (!dirty_fit.ok()) continue;
    ++accepted;
    const double e_dirty =
        heading_error_deg(dirty_log, dirty_log.raw, dirty_fit.calibration);
    const double e_clean =
        heading_error_deg(clean_log, clean_log.raw, clean_fit.calibration);
    dirty += e_dirty * e_dirty;
    clean += e_clean * e_clean;
  }
  EXPECT_EQ(accepted, kDraws);
  std::printf("RMS heading error: with outliers %.3f deg, clean %.3f deg\n",
              std::sqrt(dirty / accepted), std::sqrt(clean / accepted));
  EXPECT_LE(std::sqrt(dirty / accepted), 1.25 * std::sqrt(clean / accepted));
}

}  // namespace
}  // namespace magcal
