// Scenarios and checks shared by the joint (gravity) fit's suites: the simulator's
// inertial scenarios of issue 13, the magnitude-only references, and the heading error
// under the true attitude.
#ifndef MAGCAL_TESTS_GRAVITY_FIT_SCENARIOS_H_
#define MAGCAL_TESTS_GRAVITY_FIT_SCENARIOS_H_

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "algebraic_fit.h"
#include "gravity_fit.h"
#include "magcal/fit.h"
#include "magcal/simulate.h"
#include "refine.h"

namespace magcal::internal::gravity_test {

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kDegToRad = kPi / 180.0;
// Issue 13's level-only scenario: turns with tilts within +-25 deg.
inline constexpr double kLevelTilt = 25.0;
// A misalignment of a few degrees about every axis (an MPU-9250's AK8963 after the axis
// swap is within about 2 deg of the accelerometer's).
inline const Eigen::Vector3d kMisalignment(0.02, -0.015, 0.03);  // rotation vector, rad

struct Scenario {
  Trajectory trajectory = Trajectory::kLevelVehicle;
  std::uint64_t seed = 1;
  double max_tilt_deg = kLevelTilt;  // pitch and roll each
  double gradient_spread = 0.0;
  bool misaligned = true;
  double quantisation = 0.15;
  double speed_mps = 0.5;
  Eigen::Vector3d lever_arm_m = Eigen::Vector3d(0.10, 0.05, 0.02);  // the simulator's
  // Issue 12's model error (SimulationOptions): none by default.
  double disturbance_rms = 0.0;
  Eigen::Vector3d offset_drift = Eigen::Vector3d::Zero();
  double dwell_fraction = 0.0;
};

inline Simulation simulate_scenario(const Scenario& scenario) {
  SimulationOptions options;
  options.truth = make_distortion(Eigen::Vector3d(12.0, -30.0, 45.0),
                                  Eigen::Vector3d(1.15, 0.92, 0.85),
                                  Eigen::Vector3d(0.3, -0.2, 0.5), 50.0);
  options.trajectory = scenario.trajectory;
  options.max_tilt_deg = scenario.max_tilt_deg;
  options.inertial = true;
  options.quantisation = scenario.quantisation;
  options.gradient_spread = scenario.gradient_spread;
  options.seed = scenario.seed;
  // A robot or a drone taxiing on the ground at walking pace: at the default 5 m/s a car
  // turning is never quasi-static (its down is off by 6 deg in the median sample).
  options.vehicle_speed_mps = scenario.speed_mps;
  options.lever_arm_m = scenario.lever_arm_m;
  options.disturbance_rms = scenario.disturbance_rms;
  options.offset_drift = scenario.offset_drift;
  options.dwell_fraction = scenario.dwell_fraction;
  if (scenario.misaligned) {
    options.body_R_mag =
        Eigen::AngleAxisd(kMisalignment.norm(), kMisalignment.normalized())
            .toRotationMatrix();
  }
  std::string error;
  EXPECT_TRUE(options.Validate(&error)) << error;
  return simulate(options);
}

// The magnitude-only pipeline's estimate: algebraic start, then the ML refinement;
// success false when it refuses (the start's ellipsoid is kept for the joint fit).
struct MagnitudeOnly {
  bool success = false;
  Ellipsoid ellipsoid;
};

inline MagnitudeOnly magnitude_only(const Eigen::Matrix3Xd& raw) {
  MagnitudeOnly out;
  AlgebraicFit start = algebraic_fit(raw, Model::kSymmetric);
  if (start.status != FitStatus::kOk) start = algebraic_fit(raw, Model::kSphere);
  EXPECT_EQ(start.status, FitStatus::kOk);
  out.ellipsoid = start;
  const RefineResult refined = refine(raw, start, RefineOptions());
  if (refined.success) {
    out.success = true;
    out.ellipsoid = refined.ellipsoid;
  }
  return out;
}

// RMS heading error (deg) of h_body = alignment W (m - b) against the truth's, both
// turned to the world by the true orientation (simulate.h).
inline double heading_error_deg(const Simulation& sim, const Eigen::Vector3d& offset,
                                const Eigen::Matrix3d& soft_iron,
                                const Eigen::Matrix3d& alignment) {
  double sum = 0.0;
  for (Eigen::Index i = 0; i < sim.raw.cols(); ++i) {
    const Eigen::Quaterniond& q = sim.orientations[static_cast<std::size_t>(i)];
    const Eigen::Vector3d est = q * (alignment * soft_iron * (sim.raw.col(i) - offset));
    const Eigen::Vector3d tru = q * (sim.body_R_mag * sim.truth.apply(sim.raw.col(i)));
    const double d = std::remainder(
        std::atan2(est.y(), est.x()) - std::atan2(tru.y(), tru.x()), 2.0 * kPi);
    sum += d * d;
  }
  return std::sqrt(sum / static_cast<double>(sim.raw.cols())) / kDegToRad;
}

inline double heading_error_deg(const Simulation& sim, const GravityFitResult& fit) {
  return heading_error_deg(sim, fit.offset, fit.soft_iron, fit.alignment);
}

inline double heading_error_deg(const Simulation& sim, const Ellipsoid& ellipsoid) {
  return heading_error_deg(sim, ellipsoid.centre, ellipsoid.shape.inverse(),
                           Eigen::Matrix3d::Identity());
}

inline GravityFitResult joint_fit(const Simulation& sim, const Ellipsoid& start,
                                  GravityFitOptions options = GravityFitOptions()) {
  const Eigen::VectorXd weights = Eigen::VectorXd::Ones(sim.raw.cols());
  return fit_with_gravity(sim.raw, sim.accel_mps2, sim.gyro_radps, weights, start,
                          options);
}

// The error of the estimate in the covariance's order (gravity_fit.h): b, W at unit
// field, the rotation vector of R_est R_true^T, the dip.
inline Eigen::VectorXd parameter_error(const Simulation& sim, const GravityFitResult& fit,
                                       double inclination_deg) {
  Eigen::VectorXd e(13);
  e.head<3>() = fit.offset - sim.truth.offset;
  e.segment<6>(3) =
      upper_triangle(fit.soft_iron - sim.truth.soft_iron / sim.truth.field_strength);
  const Eigen::AngleAxisd rotation(fit.alignment * sim.body_R_mag.transpose());
  e.segment<3>(9) = rotation.angle() * rotation.axis();
  e(12) = fit.dip_rad - inclination_deg * kDegToRad;
  return e;
}

// The misalignment's error against its bound from the covariance.
inline void ExpectMisalignmentWithin(const Simulation& sim, const GravityFitResult& fit,
                                     double factor) {
  const Eigen::Vector3d error = parameter_error(sim, fit, 60.0).segment<3>(9);
  const double bound = std::sqrt(fit.covariance.block<3, 3>(9, 9).trace());
  std::printf("misalignment error %.4f deg, bound (1 sigma RMS) %.4f deg\n",
              error.norm() / kDegToRad, bound / kDegToRad);
  EXPECT_LE(error.norm(), factor * bound);
}

// fit(), the magnitude-only pipeline with its acceptance: the heading error of its
// calibration, or NaN when it refuses.
inline double pipeline_heading_error_deg(const Simulation& sim) {
  const FitSummary summary = fit(sim.raw, FitOptions());
  if (!summary.ok()) return std::nan("");
  return heading_error_deg(sim, summary.calibration.offset, summary.calibration.soft_iron,
                           Eigen::Matrix3d::Identity());
}

// A drone on the ground or a robot turned on the spot: the level-vehicle trajectory
// (turns, tilts within +-25 deg) with the sensor at the centre of rotation, so the
// accelerometer reads gravity and white noise only (issue 13's "white noise").
inline Scenario turning_in_place(std::uint64_t seed) {
  Scenario scenario;
  scenario.seed = seed;
  scenario.speed_mps = 0.0;
  scenario.lever_arm_m = Eigen::Vector3d::Zero();
  return scenario;
}

}  // namespace magcal::internal::gravity_test

#endif  // MAGCAL_TESTS_GRAVITY_FIT_SCENARIOS_H_
