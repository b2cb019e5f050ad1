// Synthetic magnetometer data with known truth: for tests, the demo sample and the
// simulated serial device.
//
// The world field f has strength field_strength and inclination `inclination_deg`
// (below the horizon, towards north). The device turns through a trajectory of
// orientations R(t) (body to world); the undistorted body-frame field is h = R^T f, and
// the raw sample is the inverse of the model in calibration.h:
//   m = W^-1 h + b + noise, then quantised.
#ifndef MAGCAL_SIMULATE_H_
#define MAGCAL_SIMULATE_H_

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <vector>

#include "magcal/calibration.h"

namespace magcal {

enum class Trajectory {
  kTumble,           // random orientations over all of SO(3): the field covers the sphere
  kFigureEight,      // the figure-eight hand motion: yaw sweeps with +-90 deg pitch/roll
  kYawOnly,          // yaw all round, tilt within +-max_tilt_deg (a device kept flat)
  kUpperHemisphere,  // any yaw, tilt up to 90 deg: the device is never turned upside
                     // down. With inclination_deg = -90 (field straight up) the field
                     // directions fill exactly the upper hemisphere of the sensor frame.
  kCap,  // field directions within cap_half_angle_deg of one random direction
};

const char* to_string(Trajectory trajectory);
bool parse_trajectory(const std::string& text, Trajectory* trajectory);

struct SimulationOptions {
  // The distortion to simulate. truth.field_strength is |h| in truth.field_units.
  Calibration truth;
  Trajectory trajectory = Trajectory::kTumble;
  std::int64_t samples = 14326;  // the thesis's example size
  // Inclination of the world field below the horizon, degrees. 60: mid-latitude Europe.
  // World frame: x north, y west, z up.
  double inclination_deg = 60.0;
  // Tilt limit for kYawOnly, degrees.
  double max_tilt_deg = 20.0;
  // Half-angle of the cap for kCap, degrees (60 = a 120 degree cap).
  double cap_half_angle_deg = 60.0;
  // Isotropic white noise sigma per axis, raw units. 0.3 uT: AK8963 datasheet-like.
  double noise_sigma = 0.3;
  // Quantisation step, raw units; 0 = none. AK8963 16-bit: 0.15 uT per count.
  double quantisation = 0.15;
  // Fraction of samples replaced by outlier bursts, and the burst length in samples.
  double outlier_fraction = 0.0;
  int outlier_burst_length = 20;
  // Outlier magnitude: a disturbance of this many times |h| added in a random direction.
  double outlier_magnitude = 1.0;
  // Sample rate for the time column, Hz.
  double rate_hz = 100.0;
  std::uint64_t seed = 1;
};

struct Simulation {
  Eigen::Matrix3Xd raw;         // 3 x N raw samples, raw units
  Eigen::Matrix3Xd directions;  // 3 x N true unit directions of h (body frame)
  std::vector<double> time_s;   // N sample times
  std::vector<bool> outlier;    // N: sample is part of an outlier burst
  // N body-to-world orientations (world x north, y west, z up); an accelerometer at rest
  // reads +g along the body-frame up vector orientations[i].conjugate() * z.
  std::vector<Eigen::Quaterniond> orientations;
  Calibration truth;
};

Simulation simulate(const SimulationOptions& options);

// A distortion with the given offset, soft-iron eigenvalues (of W^-1, i.e. the
// ellipsoid's semi-axes divided by the field) and axis rotation (angle-axis, radians).
Calibration make_distortion(const Eigen::Vector3d& offset,
                            const Eigen::Vector3d& semi_axes_over_field,
                            const Eigen::Vector3d& rotation_angle_axis,
                            double field_strength);

// The bundled sample's truth: the ellipsoid from the thesis's numerical example
// (centre (-14.2737, 0.3695, -74.5737) uT, radii 47.8603, 47.0252, 42.8517 uT) with a
// small rotation of the soft-iron axes that the thesis's axis-aligned method cannot
// represent.
Calibration thesis_truth();

}  // namespace magcal

#endif  // MAGCAL_SIMULATE_H_
