// The synthetic scenarios the on-device fit is checked on, and how to run it on them.
//
// The scenarios are the library's accuracy suite (tests/accuracy_test.cc) plus the
// figure-eight hand motion (a continuous trajectory, so the device sees the sphere fill
// slowly, unlike the suite's independent orientations) and the two data sets the
// library refuses. magcal::simulate gives the samples and the truth.
#ifndef MAGCAL_TESTS_FIRMWARE_MAGFIT_SCENARIOS_H_
#define MAGCAL_TESTS_FIRMWARE_MAGFIT_SCENARIOS_H_

#include <Eigen/Core>
#include <cstdint>
#include <ostream>
#include <string>
#include <vector>

#include "magcal/calibration.h"
#include "magcal/fit.h"
#include "magcal/simulate.h"
#include "magfit.h"

namespace magcal::firmware_test {

struct Scenario {
  std::string name;
  Trajectory trajectory = Trajectory::kTumble;
  Calibration truth = thesis_truth();
  double noise_sigma = 0.3;  // uT per axis, as the library's suite
  double quantisation = 0.0;
  double outlier_fraction = 0.0;
  bool refused = false;  // the library refuses it (coverage about a third)
};

// GoogleTest prints a parameter by its name.
inline std::ostream& operator<<(std::ostream& out, const Scenario& scenario) {
  return out << scenario.name;
}

// full_sphere, upper_hemisphere, strong_soft_iron, large_offset, ak8963_quantisation,
// figure_eight, outlier_bursts, cap_120deg, flat_yaw_20deg.
std::vector<Scenario> scenarios();
const Scenario& scenario(const std::string& name);

// The simulation of trial `trial` (fixed seed per scenario and trial) with `samples`.
Simulation simulate_trial(const Scenario& scenario, int trial, std::int64_t samples);

// The samples in float, as the firmware sees them (3 x N, row-major per sample).
std::vector<float> to_float(const Eigen::Matrix3Xd& raw);

// Runs the device fit on float samples (x, y, z per sample). `fit` is large (about
// 14 KB): pass a static one.
MagfitResult run_device(Magfit* fit, const std::vector<float>& samples,
                        const MagfitSettings& settings = kDefaultMagfitSettings);

Calibration to_calibration(const FirmwareCalibration& calibration);

// The library's options with the device's coverage rule: the device refuses below half
// the sphere's cells (magfit.h's min_coverage), where the library's default lets the
// predicted heading error decide (a flat sweep calibrates a vehicle). Its predicted
// heading error is the 3-D direction error over the sphere from white noise, which the
// library reports as FitSummary::predicted_direction_error_deg.
inline FitOptions device_rules() {
  FitOptions options;
  options.min_coverage = 0.5;
  return options;
}

}  // namespace magcal::firmware_test

#endif  // MAGCAL_TESTS_FIRMWARE_MAGFIT_SCENARIOS_H_
