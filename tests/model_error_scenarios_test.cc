// Issue 12 on the simulator's model-error scenarios: a field that varies over the volume
// the device moves through, a disturbance correlated in time, dwell, a slow offset drift.
// On each (a hand tumbling the device smoothly, 14,326 samples at 100 Hz, five draws)
// fit() with its defaults accepts, and the median over the draws of the heading error
// the calibration adds over the log's own attitudes, over the predicted heading error,
// lies in [0.5, 2]. Where the device lingers the direction-balanced fit beats the
// time-weighted one.
//
// The measured heading error is the one the calibration adds (simulate.h's attitudes):
// the heading of R C.apply(m) against that of R truth.apply(m) for the same m, so the
// field's own variation and the sensor's noise are not counted as the calibration's.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <vector>

#include "magcal/fit.h"
#include "magcal/simulate.h"

namespace magcal {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kDraws = 5;

// RMS heading difference (deg) between `estimate` and the truth over the log (world x
// north, y west, z up: heading = atan2(-y, x)).
double heading_error_deg(const Simulation& simulation, const Calibration& estimate) {
  double sum = 0.0;
  for (Eigen::Index i = 0; i < simulation.raw.cols(); ++i) {
    const Eigen::Quaterniond& q = simulation.orientations[static_cast<std::size_t>(i)];
    const Eigen::Vector3d a = q * estimate.apply(simulation.raw.col(i));
    const Eigen::Vector3d b = q * simulation.truth.apply(simulation.raw.col(i));
    const double d =
        std::remainder(std::atan2(-a.y(), a.x()) - std::atan2(-b.y(), b.x()), 2.0 * kPi);
    sum += d * d;
  }
  return std::sqrt(sum / static_cast<double>(simulation.raw.cols())) * 180.0 / kPi;
}

double median(std::vector<double> values) {
  std::sort(values.begin(), values.end());
  const std::size_t n = values.size();
  return n % 2 == 1 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
}

SimulationOptions smooth_tumble(std::uint64_t seed) {
  SimulationOptions options;
  options.truth = thesis_truth();
  options.trajectory = Trajectory::kSmoothTumble;
  options.seed = seed;
  return options;
}

struct Outcome {
  int accepted = 0;
  std::vector<double> measured;  // deg, every draw
  std::vector<double> ratios;    // measured / predicted, accepted draws
};

Outcome run(const std::function<void(SimulationOptions*)>& scenario,
            const FitOptions& fit_options = FitOptions()) {
  Outcome outcome;
  for (int draw = 1; draw <= kDraws; ++draw) {
    SimulationOptions options = smooth_tumble(static_cast<std::uint64_t>(draw));
    scenario(&options);
    const Simulation simulation = simulate(options);
    const FitSummary summary = fit(simulation.raw, fit_options);
    if (summary.status != FitStatus::kOk &&
        summary.status != FitStatus::kHeadingErrorTooLarge) {
      ADD_FAILURE() << "draw " << draw << ": " << summary.message;
      continue;
    }
    const double measured = heading_error_deg(simulation, summary.calibration);
    outcome.measured.push_back(measured);
    if (!summary.ok()) continue;
    ++outcome.accepted;
    outcome.ratios.push_back(measured / summary.predicted_heading_error_deg);
    std::printf("  draw %d: %.3f deg, predicted %.3f\n", draw, measured,
                summary.predicted_heading_error_deg);
  }
  return outcome;
}

void expect_honest(const char* name, const Outcome& outcome) {
  ASSERT_FALSE(outcome.ratios.empty()) << name;
  const double ratio = median(outcome.ratios);
  std::printf(
      "%s: accepted %d of %d, median heading error %.3f deg, median measured / "
      "predicted %.2f\n",
      name, outcome.accepted, kDraws, median(outcome.measured), ratio);
  EXPECT_EQ(outcome.accepted, kDraws) << name;
  EXPECT_GE(ratio, 0.5) << name;
  EXPECT_LE(ratio, 2.0) << name;
}

TEST(ModelErrorScenarios, FieldVaryingOverTheVolume) {
  // 1 and 3 % over the volume the hand moves through (a lab).
  expect_honest("gradient 1 %",
                run([](SimulationOptions* o) { o->gradient_spread = 0.01; }));
  expect_honest("gradient 3 %",
                run([](SimulationOptions* o) { o->gradient_spread = 0.03; }));
}

TEST(ModelErrorScenarios, DisturbanceCorrelatedInTime) {
  // 1 % of the field, correlated over 3 s.
  expect_honest("disturbance 1 %", run([](SimulationOptions* o) {
                  o->disturbance_rms = 0.01;
                  o->disturbance_correlation_s = 3.0;
                }));
}

TEST(ModelErrorScenarios, SlowOffsetDrift) {
  // About 2 % of the 45.9 uT field over the log (temperature).
  expect_honest("drift", run([](SimulationOptions* o) {
                  o->offset_drift = Eigen::Vector3d(0.6, -0.5, 0.4);
                }));
}

TEST(ModelErrorScenarios, Dwell) {
  // 70 % of the log at 5 attitudes, white noise only.
  expect_honest("dwell", run([](SimulationOptions* o) {
                  o->dwell_fraction = 0.7;
                  o->dwell_attitudes = 5;
                }));
}

TEST(ModelErrorScenarios, DwellInALab) {
  // 70 % of the log at 5 attitudes, in a field varying by 2 %: the time-weighted fit
  // favours the lingering attitudes' part of the field; the balanced one does not.
  const auto scenario = [](SimulationOptions* o) {
    o->dwell_fraction = 0.7;
    o->dwell_attitudes = 5;
    o->gradient_spread = 0.02;
  };
  const Outcome balanced = run(scenario);
  expect_honest("dwell, balanced", balanced);
  FitOptions time_weighted;
  time_weighted.weighting = Weighting::kTime;
  const Outcome timed = run(scenario, time_weighted);
  std::printf("dwell: median heading error balanced %.3f deg, time-weighted %.3f deg\n",
              median(balanced.measured), median(timed.measured));
  EXPECT_LT(median(balanced.measured), median(timed.measured));
}

}  // namespace
}  // namespace magcal
