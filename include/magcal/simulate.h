// Synthetic magnetometer data with known truth: for tests, the demo sample and the
// simulated serial device.
//
// The world field f0 has strength truth.field_strength and inclination `inclination_deg`
// (below the horizon, towards north). The device turns through a trajectory of
// orientations R(t) (body to world; the body frame is the accelerometer's) and its sensor
// moves along positions p(t) (world frame, m). The field at the sensor is
//   f(t) = f0 + G (p(t) - p_mean) + d(t)
// with G a constant gradient (SimulationOptions::gradient_spread) about the mean sensor
// position p_mean and d(t) a time-correlated disturbance (disturbance_rms); both are zero
// by default. In the magnetometer's own frame the field is h = body_R_mag^T R^T f, and
// the raw sample is the inverse of the model in calibration.h (issue 13's h_body =
// body_R_mag W (m - b)):
//   m = W^-1 h + b(t) + noise, then quantised,
// with b(t) = b + (t / T - 1/2) offset_drift over a log of duration T (b = truth.offset,
// the mid-log offset). With the defaults (f = f0, b(t) = b, body_R_mag = I) this is
// m = W^-1 R^T f0 + b + noise, and every trajectory draws what it always has for a seed.
//
// Clocks and frames. Sample i is stamped t_i = i / rate_hz. Between samples the body
// turns at a constant body rate from one orientation to the next (the geodesic; before
// the first sample and after the last, at the rate of the step next to it). The
// accelerometer and the gyroscope sample at t_i, in the body frame; the gyroscope reads
// the body rate w (R' = R [w]x) at t_i, so that its rate less the bias, integrated by
// the trapezoid rule over the time column, C_k+1 = C_k Exp((w_k + w_k+1) / 2 dt),
// gives R_i^T R_j back without a shift in time (over 1 s at 100 Hz the trapezoid
// rule's own error is 0.08-0.13 mrad RMS, against 0.35 mrad from the default noise;
// tests/simulate_timing_test.cc). The magnetometer samples at t_i + d (d =
// mag_delay_s), in its own frame: its h_i is body_R_mag^T R(t_i + d)^T f
// (Simulation::mag_orientations), so between its samples i and j the field it sees
// turns by body_R_mag^T (R(t_i + d)^T R(t_j + d))^T body_R_mag, the gyroscope's turn
// over [t_i + d, t_j + d] in the magnetometer's frame (body_R_mag = I and d = 0 by
// default).
//
// The heading error a calibration C adds, under the true orientations: heading of
// R body_R_mag C.apply(m) against heading of R body_R_mag truth.apply(m), R the
// magnetometer's orientation (mag_orientations; the noise-free truth.apply(m) is h;
// world x north, y west, z up).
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
  kCap,              // field directions within cap_half_angle_deg of one random direction
  // A hand tumbling the device smoothly: the body rate is a smooth random process
  // (angular_rate_rms_radps, angular_rate_correlation_s), so the orientation, and with
  // it any error tied to attitude, changes continuously in time. At 1 rad/s it covers
  // the sphere of field directions within the 14,326 samples (143 s) of a log at 100 Hz.
  kSmoothTumble,
  // A car or a drone on the ground turning: random smooth speed and yaw rate
  // (vehicle_speed_mps, vehicle_turn_rate_radps) on a horizontal path, pitch and roll
  // each smooth and within +-max_tilt_deg. The sensor moves along the path.
  kLevelVehicle,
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
  // Tilt limit for kYawOnly and kLevelVehicle (pitch and roll each), degrees.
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

  // --- kSmoothTumble ---
  // RMS of the body rate's magnitude, rad/s. 1: a hand turning a device at an easy pace.
  double angular_rate_rms_radps = 1.0;
  // Correlation time of the body rate (the integral of its autocorrelation), s. The rate
  // is white noise through two first-order low-passes of time constant half this, so it
  // is smooth like a hand's (an Ornstein-Uhlenbeck process itself would make the
  // angular acceleration white). 1: a hand changes the axis it turns about each second.
  double angular_rate_correlation_s = 1.0;

  // --- kLevelVehicle ---
  // Mean ground speed, m/s (it varies smoothly by up to 25 %). 5: manoeuvres in a car
  // park, or a drone taxiing.
  double vehicle_speed_mps = 5.0;
  // RMS yaw rate, rad/s (correlation time 4 s). 0.3 rad/s = 17 deg/s: a car turning;
  // with the speed, lateral accelerations of about 1.5 m/s^2 RMS.
  double vehicle_turn_rate_radps = 0.3;

  // --- The sensor's position (world frame, m): p = R lever_arm_m + path ---
  // The path is the vehicle's for kLevelVehicle; for the hand-held trajectories it is
  // the hand's slow wander, a smooth random process per axis.
  // From the centre of rotation (a wrist, a vehicle's reference point) to the sensor,
  // body frame, m. 0.1 m: a phone held in a hand turning at the wrist.
  Eigen::Vector3d lever_arm_m = Eigen::Vector3d(0.10, 0.05, 0.02);
  // RMS per axis of the hand's wander, m. 0.05: with the lever arm the sensor moves
  // over about 0.3 m.
  double wander_m = 0.05;
  // Correlation time of the wander (as angular_rate_correlation_s), s. 10: slow.
  double wander_correlation_s = 10.0;

  // --- Model error (issue 12): each off (zero) by default ---
  // A constant field gradient G (world frame; symmetric and traceless, so the field is
  // curl- and divergence-free as a real one is; its orientation is random with the
  // seed), scaled so that |f0 + G (p - p_mean)| varies over the sensor's positions by
  // this fraction of the field strength (max minus min). 0.02: a lab, 2 % over the
  // volume a hand moves through. Needs a moving sensor (lever_arm_m or wander_m).
  double gradient_spread = 0.0;
  // A world-frame field disturbance d(t), each axis a first-order (Ornstein-Uhlenbeck)
  // process: RMS of |d| as a fraction of the field strength (e.g. 0.01), and its
  // correlation time, s (3: a passing vehicle, a lift, a slowly changing current).
  double disturbance_rms = 0.0;
  double disturbance_correlation_s = 3.0;
  // Dwell: this fraction of the samples holds dwell_attitudes attitudes, spread evenly
  // through the log (the trajectory pauses there; the noise, drift, disturbance and
  // wander go on). The rest is the trajectory's normal motion. E.g. 0.7 at 5 attitudes:
  // a user who lingers, which time-weighting fits favour. In [0, 1).
  double dwell_fraction = 0.0;
  int dwell_attitudes = 5;
  // Slow offset drift (temperature), raw units: b(t) = b + (t / T - 1/2) offset_drift,
  // from b - drift/2 at the first sample to b + drift/2 at the last; truth.offset = b is
  // the mid-log offset.
  Eigen::Vector3d offset_drift = Eigen::Vector3d::Zero();

  // --- Accelerometer and gyroscope (issue 13), in the body frame ---
  // Simulate them (Simulation::accel_mps2, gyro_radps). The trajectories that draw an
  // independent orientation per sample (tumble, yaw-only, upper-hemisphere, cap) are
  // poses at rest: the accelerometer reads gravity and the gyroscope its bias. The
  // smooth ones (smooth-tumble, level-vehicle) read their motion. figure-eight is
  // refused: its white 2-degree tremor per sample is no motion a gyroscope could see.
  bool inertial = false;
  // Gravity, m/s^2 (standard gravity). An accelerometer at rest reads +g along up.
  double gravity_mps2 = 9.80665;
  // White noise per axis. 0.03 m/s^2 and 0.002 rad/s: the MPU-9250's noise densities
  // (300 ug/sqrt(Hz), 0.01 dps/sqrt(Hz)) over a 100 Hz bandwidth.
  double accel_noise_mps2 = 0.03;
  double gyro_noise_radps = 0.002;
  // Constant gyroscope bias, rad/s: about 1 deg/s per axis, well within the MPU-9250's
  // +-5 deg/s zero-rate offset.
  Eigen::Vector3d gyro_bias_radps = Eigen::Vector3d(0.02, -0.01, 0.015);
  // The rotation from the magnetometer's frame to the body (accelerometer) frame,
  // v_body = body_R_mag v_mag: the misalignment of issue 13. Identity by default.
  Eigen::Matrix3d body_R_mag = Eigen::Matrix3d::Identity();
  // The magnetometer's timing against its time stamps, s: its sample i holds the field
  // at t_i + mag_delay_s, under the orientation and at the position of that time (the
  // motion between samples, above; the disturbance interpolated linearly), while the
  // accelerometer and the gyroscope stay at t_i. Positive: the magnetometer samples
  // later than its stamp says (the BROAD trials' magnetometer is offset by about
  // -0.0107 s against their gyroscope). Finite and within (-1, 1) s: a sensor's filter
  // and read latency are milliseconds to tens of them (the gyroscope-aided fit believes
  // at most 0.1 s), a second is a log whose columns do not belong together, and the
  // motion beyond the log's ends is extrapolated. Nonzero only for smooth-tumble and
  // level-vehicle: the other trajectories have no motion between their samples.
  double mag_delay_s = 0.0;

  // True when the truth is valid and every option is finite and in range (the ranges
  // magcal_sim's flags allow), body_R_mag is a rotation, gradient_spread > 0 has a
  // moving sensor, inertial is not asked of kFigureEight and a nonzero mag_delay_s has
  // a smooth trajectory. Otherwise false, with the reason in *error (which may be
  // null).
  bool Validate(std::string* error) const;
};

struct Simulation {
  Eigen::Matrix3Xd raw;  // 3 x N raw samples, raw units
  // 3 x N true unit directions of h, the magnetometer's frame (the body frame when
  // body_R_mag = I): noise-free truth.apply(m) / |truth.apply(m)|.
  Eigen::Matrix3Xd directions;
  std::vector<double> time_s;  // N sample times (the stamps; see mag_delay_s)
  std::vector<bool> outlier;   // N: sample is part of an outlier burst
  std::vector<bool> dwell;     // N: the attitude is held from the sample before (dwell)
  // N body-to-world orientations at the stamps t_i (world x north, y west, z up), the
  // accelerometer's and the gyroscope's; an accelerometer at rest reads +g along the
  // body-frame up vector orientations[i].conjugate() * z.
  std::vector<Eigen::Quaterniond> orientations;
  // N body-to-world orientations at the magnetometer's sample times t_i + mag_delay_s:
  // orientations itself when mag_delay_s = 0.
  std::vector<Eigen::Quaterniond> mag_orientations;
  // 3 x N sensor positions at the stamps, world frame, m.
  Eigen::Matrix3Xd positions_m;
  // 3 x N true field at the sensor at the magnetometer's sample times, world frame,
  // truth.field_units: f0 + G (p - p_mean) + d(t) (f0 alone by default; p_mean the mean
  // of positions_m). The truth's h is body_R_mag^T R^T field_world, R from
  // mag_orientations.
  Eigen::Matrix3Xd field_world;
  // G, world frame, field units per m (zero unless gradient_spread > 0).
  Eigen::Matrix3d field_gradient = Eigen::Matrix3d::Zero();
  Eigen::Matrix3d body_R_mag = Eigen::Matrix3d::Identity();  // as simulated
  double mag_delay_s = 0.0;                                  // as simulated
  // With SimulationOptions::inertial, 3 x N body-frame accelerometer (specific force:
  // R^T (p'' + g z) + noise, m/s^2) and gyroscope (body rate + bias + noise, rad/s)
  // samples at the stamps; else empty. Gyroscope sample i less its bias and noise is
  // the body rate at t_i: the mean of the rates of the steps either side,
  // (Log(R_i-1^T R_i) + Log(R_i^T R_i+1)) / (2 dt), the first and last step's alone at
  // the ends (zero within a dwell).
  Eigen::Matrix3Xd accel_mps2;
  Eigen::Matrix3Xd gyro_radps;
  Calibration truth;  // truth.offset is the mid-log offset b
};

// Precondition: options.Validate() is true.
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
