// A log as magcal_fit reads it, built in memory: magnetometer, accelerometer and
// gyroscope columns with their units and times. Header-only and without GoogleTest, for
// the tests, the evaluation support (real_trial.h) and the benchmarks.
#ifndef MAGCAL_TESTS_SUPPORT_INERTIAL_LOG_H_
#define MAGCAL_TESTS_SUPPORT_INERTIAL_LOG_H_

#include <Eigen/Core>
#include <cstdint>
#include <utility>
#include <vector>

#include "magcal/samples.h"

namespace magcal::test_support {

// mag_uT, accel_mps2 and gyro_radps 3 x N (uT, m/s^2, rad/s), time_s N seconds; line
// numbers 2, 3, ... (a header on line 1).
inline Samples inertial_log(Eigen::Matrix3Xd mag_uT, Eigen::Matrix3Xd accel_mps2,
                            Eigen::Matrix3Xd gyro_radps, std::vector<double> time_s) {
  Samples samples;
  samples.raw = std::move(mag_uT);
  samples.units = "uT";
  samples.accel = std::move(accel_mps2);
  samples.accel_units = "m/s^2";
  samples.gyro = std::move(gyro_radps);
  samples.gyro_units = "rad/s";
  samples.time_s = std::move(time_s);
  samples.line_numbers.resize(static_cast<std::size_t>(samples.raw.cols()));
  for (std::size_t i = 0; i < samples.line_numbers.size(); ++i) {
    samples.line_numbers[i] = static_cast<std::int64_t>(i) + 2;
  }
  return samples;
}

}  // namespace magcal::test_support

#endif  // MAGCAL_TESTS_SUPPORT_INERTIAL_LOG_H_
