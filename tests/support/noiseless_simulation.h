// The simulator suites' starting point (simulate_test.cc, simulate_timing_test.cc): a
// rotated, skewed distortion of a 50 uT field, the magnetometer's noise and
// quantisation off.
#ifndef MAGCAL_TESTS_SUPPORT_NOISELESS_SIMULATION_H_
#define MAGCAL_TESTS_SUPPORT_NOISELESS_SIMULATION_H_

#include <Eigen/Core>
#include <cstdint>

#include "magcal/simulate.h"

namespace magcal::test_support {

inline SimulationOptions noiseless(Trajectory trajectory, std::int64_t samples) {
  SimulationOptions options;
  options.truth =
      make_distortion(Eigen::Vector3d(10, -20, 30), Eigen::Vector3d(1.2, 1.0, 0.8),
                      Eigen::Vector3d(0.3, -0.2, 0.1), 50.0);
  options.trajectory = trajectory;
  options.samples = samples;
  options.noise_sigma = 0.0;
  options.quantisation = 0.0;
  return options;
}

}  // namespace magcal::test_support

#endif  // MAGCAL_TESTS_SUPPORT_NOISELESS_SIMULATION_H_
