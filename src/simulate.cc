#include "magcal/simulate.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>

#include "ellipsoid.h"
#include "field_model.h"
#include "parse_name.h"
#include "trajectory.h"

namespace magcal {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDegToRad = kPi / 180.0;

Eigen::Vector3d random_unit(std::mt19937_64& rng) {
  std::normal_distribution<double> normal(0.0, 1.0);
  Eigen::Vector3d v;
  do {
    v = Eigen::Vector3d(normal(rng), normal(rng), normal(rng));
  } while (v.norm() < 1e-9);
  return v.normalized();
}

// Pass 1, the main stream in the order it has always been drawn: per sample the
// trajectory's orientation (unless the sample dwells), then its noise, kept in
// simulation->raw until write_raw(). Fills orientations, time_s, dwell and the path.
void draw_motion_and_noise(const SimulationOptions& options,
                           const Eigen::Vector3d& field_world,
                           const Eigen::Vector3d& cap_axis, std::mt19937_64* rng,
                           Simulation* simulation, Eigen::Matrix3Xd* path_m) {
  const std::int64_t n = options.samples;
  simulation->dwell =
      internal::dwell_schedule(options.dwell_fraction, options.dwell_attitudes, n);
  const auto moving = static_cast<std::int64_t>(
      std::count(simulation->dwell.begin(), simulation->dwell.end(), false));
  internal::Motion motion(options, field_world, cap_axis, moving);
  std::normal_distribution<double> noise(0.0, 1.0);
  path_m->resize(3, n);
  Eigen::Quaterniond body_to_world = Eigen::Quaterniond::Identity();
  Eigen::Vector3d path = Eigen::Vector3d::Zero();
  for (std::int64_t i = 0; i < n; ++i) {
    const auto s = static_cast<std::size_t>(i);
    if (!simulation->dwell[s]) motion.next(rng, &body_to_world, &path);
    simulation->orientations[s] = body_to_world;
    path_m->col(i) = path;
    if (options.noise_sigma > 0.0) {
      simulation->raw.col(i) = Eigen::Vector3d(noise(*rng), noise(*rng), noise(*rng));
    } else {
      simulation->raw.col(i).setZero();
    }
    simulation->time_s[s] = static_cast<double>(i) / options.rate_hz;
  }
}

// p = R lever_arm + path, plus the hand's wander for the hand-held trajectories; into
// *carried_m the part the lever arm rides on (path and wander).
void place_sensor(const SimulationOptions& options, const Eigen::Matrix3Xd& path_m,
                  Simulation* simulation, Eigen::Matrix3Xd* carried_m) {
  const Eigen::Index n = path_m.cols();
  *carried_m = path_m;
  if (options.trajectory != Trajectory::kLevelVehicle) {
    *carried_m += internal::hand_wander(options, n);
  }
  simulation->positions_m = *carried_m;
  for (Eigen::Index i = 0; i < n; ++i) {
    simulation->positions_m.col(i) +=
        simulation->orientations[static_cast<std::size_t>(i)] * options.lever_arm_m;
  }
}

// The magnetometer's clock: sets mag_orientations and returns the sensor's positions
// at the magnetometer's sample times t_i + mag_delay_s (the stamps' own without a
// delay).
Eigen::Matrix3Xd magnetometer_positions(const SimulationOptions& options,
                                        const Eigen::Matrix3Xd& carried_m,
                                        Simulation* simulation) {
  if (options.mag_delay_s == 0.0) {
    simulation->mag_orientations = simulation->orientations;
    return simulation->positions_m;
  }
  const double shift = options.mag_delay_s * options.rate_hz;
  simulation->mag_orientations =
      internal::orientations_at(simulation->orientations, shift);
  Eigen::Matrix3Xd positions_m = internal::columns_at(carried_m, shift);
  for (Eigen::Index i = 0; i < positions_m.cols(); ++i) {
    positions_m.col(i) +=
        simulation->mag_orientations[static_cast<std::size_t>(i)] * options.lever_arm_m;
  }
  return positions_m;
}

// field_world = f0 + G (p - p_mean) + d(t), f0 = F field_direction, at the
// magnetometer's positions `mag_positions_m` and times; G scaled and p_mean taken over
// the positions at the stamps.
void model_field(const SimulationOptions& options, const Eigen::Vector3d& field_direction,
                 const Eigen::Matrix3Xd& mag_positions_m, Simulation* simulation) {
  const double field = options.truth.field_strength;
  const Eigen::Index n = simulation->positions_m.cols();
  simulation->field_world = (field * field_direction).replicate(1, n);
  if (options.gradient_spread > 0.0) {
    std::mt19937_64 stream =
        internal::random_stream(options.seed, internal::kGradientStream);
    const Eigen::Vector3d mean_m = simulation->positions_m.rowwise().mean();
    simulation->field_gradient = internal::scale_gradient(
        internal::random_gradient_shape(&stream), field * field_direction,
        simulation->positions_m.colwise() - mean_m, options.gradient_spread);
    simulation->field_world +=
        simulation->field_gradient * (mag_positions_m.colwise() - mean_m);
  }
  if (options.disturbance_rms > 0.0) {
    std::mt19937_64 stream =
        internal::random_stream(options.seed, internal::kDisturbanceStream);
    const Eigen::Matrix3Xd disturbance = internal::field_disturbance(
        options.disturbance_rms * field, options.disturbance_correlation_s,
        1.0 / options.rate_hz, n, &stream);
    simulation->field_world +=
        options.mag_delay_s == 0.0
            ? disturbance
            : internal::columns_at(disturbance, options.mag_delay_s * options.rate_hz);
  }
}

// Pass 2: m = W^-1 h + b(t) + noise, h = body_R_mag^T R^T f, R the magnetometer's
// orientation. With the defaults the arithmetic is the original's, term for term, so
// each trajectory gives the same bits.
void write_raw(const SimulationOptions& options, const Eigen::Vector3d& field_direction,
               Simulation* simulation) {
  const Eigen::Matrix3d shape = options.truth.ellipsoid_shape();
  const bool varying = options.gradient_spread > 0.0 || options.disturbance_rms > 0.0;
  const bool aligned = options.body_R_mag == Eigen::Matrix3d::Identity();
  const bool drifting = !options.offset_drift.isZero(0.0);
  const Eigen::Index n = simulation->raw.cols();
  const double field = options.truth.field_strength;
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Quaterniond& body_to_world =
        simulation->mag_orientations[static_cast<std::size_t>(i)];
    // h / F: a unit vector unless the field varies.
    Eigen::Vector3d direction =
        varying ? Eigen::Vector3d(body_to_world.conjugate() *
                                  (simulation->field_world.col(i) / field))
                : Eigen::Vector3d(body_to_world.conjugate() * field_direction);
    if (!aligned) direction = options.body_R_mag.transpose() * direction;
    Eigen::Vector3d offset = options.truth.offset;
    if (drifting) {
      const double t = n > 1 ? static_cast<double>(i) / static_cast<double>(n - 1) : 0.5;
      offset += (t - 0.5) * options.offset_drift;
    }
    Eigen::Vector3d raw = offset + shape * direction;
    if (options.noise_sigma > 0.0) {
      raw += options.noise_sigma * Eigen::Vector3d(simulation->raw.col(i));
    }
    simulation->raw.col(i) = raw;
    simulation->directions.col(i) = varying ? direction.normalized() : direction;
  }
}

// Outlier bursts: a disturbance (a magnet, a motor) of fixed direction for a burst of
// consecutive samples, of size outlier_magnitude times the raw ellipsoid's mean radius.
void add_outlier_bursts(const SimulationOptions& options, std::mt19937_64* rng,
                        Simulation* simulation) {
  const std::int64_t n = options.samples;
  if (options.outlier_fraction > 0.0 && n > 0) {
    const int length = std::max(1, options.outlier_burst_length);
    const double mean_radius =
        std::cbrt(std::abs(options.truth.ellipsoid_shape().determinant()));
    const std::int64_t target = static_cast<std::int64_t>(
        std::llround(options.outlier_fraction * static_cast<double>(n)));
    std::uniform_int_distribution<std::int64_t> start(
        0, std::max<std::int64_t>(0, n - length));
    std::int64_t marked = 0;
    // Bursts may overlap; keep adding until the target fraction is marked.
    for (int attempt = 0; marked < target && attempt < 100000; ++attempt) {
      const std::int64_t first = start(*rng);
      const Eigen::Vector3d disturbance =
          options.outlier_magnitude * mean_radius * random_unit(*rng);
      for (std::int64_t i = first; i < std::min(n, first + length) && marked < target;
           ++i) {
        if (simulation->outlier[static_cast<std::size_t>(i)]) continue;
        simulation->outlier[static_cast<std::size_t>(i)] = true;
        simulation->raw.col(i) += disturbance;
        ++marked;
      }
    }
  }
}

// The accelerometer and gyroscope, with their noise and the gyroscope's bias.
void simulate_inertial(const SimulationOptions& options, Simulation* simulation) {
  const double dt = 1.0 / options.rate_hz;
  const bool at_rest = internal::draws_independent_poses(options.trajectory);
  simulation->accel_mps2 =
      internal::specific_force(simulation->orientations, simulation->positions_m, dt,
                               options.gravity_mps2, at_rest);
  const Eigen::Index n = simulation->accel_mps2.cols();
  simulation->gyro_radps = at_rest ? Eigen::Matrix3Xd::Zero(3, n)
                                   : internal::body_rates(simulation->orientations, dt);
  std::mt19937_64 stream =
      internal::random_stream(options.seed, internal::kInertialStream);
  std::normal_distribution<double> normal(0.0, 1.0);
  for (Eigen::Index i = 0; i < n; ++i) {
    for (int k = 0; k < 3; ++k) {
      simulation->accel_mps2(k, i) += options.accel_noise_mps2 * normal(stream);
      simulation->gyro_radps(k, i) +=
          options.gyro_bias_radps(k) + options.gyro_noise_radps * normal(stream);
    }
  }
}

}  // namespace

const char* to_string(Trajectory trajectory) {
  switch (trajectory) {
    case Trajectory::kTumble:
      return "tumble";
    case Trajectory::kFigureEight:
      return "figure-eight";
    case Trajectory::kYawOnly:
      return "yaw-only";
    case Trajectory::kUpperHemisphere:
      return "upper-hemisphere";
    case Trajectory::kCap:
      return "cap";
    case Trajectory::kSmoothTumble:
      return "smooth-tumble";
    case Trajectory::kLevelVehicle:
      return "level-vehicle";
  }
  return "unknown";
}

bool parse_trajectory(const std::string& text, Trajectory* trajectory) {
  return internal::parse_name(
      text,
      {Trajectory::kTumble, Trajectory::kFigureEight, Trajectory::kYawOnly,
       Trajectory::kUpperHemisphere, Trajectory::kCap, Trajectory::kSmoothTumble,
       Trajectory::kLevelVehicle},
      trajectory);
}

Calibration make_distortion(const Eigen::Vector3d& offset,
                            const Eigen::Vector3d& semi_axes_over_field,
                            const Eigen::Vector3d& rotation_angle_axis,
                            double field_strength) {
  assert((semi_axes_over_field.array() > 0.0).all());
  assert(field_strength > 0.0);
  const double angle = rotation_angle_axis.norm();
  const Eigen::Matrix3d axes =
      angle > 0.0
          ? Eigen::AngleAxisd(angle, rotation_angle_axis / angle).toRotationMatrix()
          : Eigen::Matrix3d::Identity();
  // The raw ellipsoid is m = b + M u with M = F R diag(s) R^T; W = F M^-1.
  Calibration calibration;
  calibration.offset = offset;
  calibration.soft_iron =
      axes * semi_axes_over_field.cwiseInverse().asDiagonal() * axes.transpose();
  calibration.field_strength = field_strength;
  return calibration;
}

Calibration thesis_truth() {
  const Eigen::Vector3d centre_uT(-14.2737, 0.3695, -74.5737);
  const Eigen::Vector3d radii_uT(47.8603, 47.0252, 42.8517);
  // Field strength = geometric mean radius, so det(W) = 1 and calibrated samples stay
  // in uT, as magcal reports when no --field is given.
  const double field_uT = std::cbrt(radii_uT.prod());
  // About 18 degrees of rotation of the soft-iron axes: what an axis-aligned (per-axis
  // scale) method cannot represent.
  const Eigen::Vector3d rotation(0.05, 0.30, 0.08);
  Calibration truth = make_distortion(centre_uT, radii_uT / field_uT, rotation, field_uT);
  truth.raw_units = "uT";
  truth.field_units = "uT";
  return truth;
}

namespace {

std::string number(double value) {
  char text[32];
  std::snprintf(text, sizeof text, "%g", value);
  return text;
}

// "name must be in [low, high], got value" unless low <= value <= high (NaN fails).
bool in_range(const char* name, double value, double low, double high,
              std::string* error) {
  if (value >= low && value <= high) return true;
  if (error != nullptr) {
    *error = std::string(name) + " must be in [" + number(low) + ", " + number(high) +
             "], got " + number(value);
  }
  return false;
}

bool fails(const std::string& why, std::string* error) {
  if (error != nullptr) *error = why;
  return false;
}

}  // namespace

bool SimulationOptions::Validate(std::string* error) const {
  std::string why;
  if (!truth.Validate(&why)) return fails("truth: " + why, error);
  constexpr double kLarge = 1e6;
  // The largest |component|, NaN unless all are finite (so that the range check fails).
  auto largest = [](const Eigen::Vector3d& v) {
    return v.allFinite() ? v.cwiseAbs().maxCoeff() : std::nan("");
  };
  const struct {
    const char* name;
    double value, low, high;
  } kRanges[] = {
      {"samples", static_cast<double>(samples), 0, 1e9},
      {"inclination_deg", inclination_deg, -90, 90},
      {"max_tilt_deg", max_tilt_deg, 0, 90},
      {"cap_half_angle_deg", cap_half_angle_deg, 0, 180},
      {"noise_sigma", noise_sigma, 0, kLarge},
      {"quantisation", quantisation, 0, kLarge},
      {"outlier_fraction", outlier_fraction, 0, 1},
      {"outlier_burst_length", static_cast<double>(outlier_burst_length), 1, kLarge},
      {"outlier_magnitude", outlier_magnitude, 0, 1e3},
      {"rate_hz", rate_hz, 1e-3, 1e7},
      {"angular_rate_rms_radps", angular_rate_rms_radps, 0, 1e3},
      {"angular_rate_correlation_s", angular_rate_correlation_s, 1e-6, kLarge},
      {"vehicle_speed_mps", vehicle_speed_mps, 0, 1e3},
      {"vehicle_turn_rate_radps", vehicle_turn_rate_radps, 0, 1e2},
      {"lever_arm_m (largest axis)", largest(lever_arm_m), 0, 1e3},
      {"wander_m", wander_m, 0, 1e3},
      {"wander_correlation_s", wander_correlation_s, 1e-6, kLarge},
      // Beyond half the field a constant gradient would take |f| near zero.
      {"gradient_spread", gradient_spread, 0, 0.5},
      {"disturbance_rms", disturbance_rms, 0, 0.5},
      {"disturbance_correlation_s", disturbance_correlation_s, 1e-6, kLarge},
      {"dwell_fraction", dwell_fraction, 0, 0.99},
      {"dwell_attitudes", static_cast<double>(dwell_attitudes), 1, kLarge},
      {"offset_drift (largest axis)", largest(offset_drift), 0, Calibration::kMaxOffset},
      {"gravity_mps2", gravity_mps2, 1e-3, 1e3},
      {"accel_noise_mps2", accel_noise_mps2, 0, 1e3},
      {"gyro_noise_radps", gyro_noise_radps, 0, 1e3},
      {"gyro_bias_radps (largest axis)", largest(gyro_bias_radps), 0, 1e3},
  };
  for (const auto& range : kRanges) {
    if (!in_range(range.name, range.value, range.low, range.high, error)) return false;
  }
  if (!body_R_mag.allFinite() ||
      !(body_R_mag.transpose() * body_R_mag)
           .isApprox(Eigen::Matrix3d::Identity(), 1e-9) ||
      !(body_R_mag.determinant() > 0.0)) {
    return fails("body_R_mag must be a rotation (orthonormal, determinant +1)", error);
  }
  if (gradient_spread > 0.0 && trajectory != Trajectory::kLevelVehicle &&
      lever_arm_m.isZero(0.0) && wander_m == 0.0) {
    return fails(
        "gradient_spread needs a moving sensor: a lever_arm_m or wander_m above zero",
        error);
  }
  if (!(std::abs(mag_delay_s) < 1.0)) {
    return fails(
        "mag_delay_s must be finite and within (-1, 1) s, got " + number(mag_delay_s),
        error);
  }
  if (mag_delay_s != 0.0 && trajectory != Trajectory::kSmoothTumble &&
      trajectory != Trajectory::kLevelVehicle) {
    return fails(std::string("mag_delay_s needs a motion between the samples: use "
                             "smooth-tumble or level-vehicle (") +
                     to_string(trajectory) +
                     (trajectory == Trajectory::kFigureEight
                          ? "'s tremor is white per sample)"
                          : " draws an independent pose per sample)"),
                 error);
  }
  if (inertial && trajectory == Trajectory::kFigureEight) {
    return fails(
        "inertial: the figure-eight's white tremor per sample is no motion a gyroscope "
        "could see; use smooth-tumble, level-vehicle or an independent-pose trajectory",
        error);
  }
  return true;
}

Simulation simulate(const SimulationOptions& options) {
  assert(options.Validate(nullptr));
  const std::int64_t n = options.samples;
  std::mt19937_64 rng(options.seed);

  Simulation simulation;
  simulation.truth = options.truth;
  simulation.body_R_mag = options.body_R_mag;
  simulation.mag_delay_s = options.mag_delay_s;
  simulation.raw.resize(3, n);
  simulation.directions.resize(3, n);
  simulation.time_s.resize(static_cast<std::size_t>(n));
  simulation.outlier.assign(static_cast<std::size_t>(n), false);
  simulation.orientations.resize(static_cast<std::size_t>(n));

  const double inclination = options.inclination_deg * kDegToRad;
  // World frame: x north, y west, z up. The field points north and dips below the
  // horizon by the inclination.
  const Eigen::Vector3d field_world(std::cos(inclination), 0.0, -std::sin(inclination));
  // kCap: the cap's centre in the body frame, fixed for the run.
  const Eigen::Vector3d cap_axis = random_unit(rng);

  Eigen::Matrix3Xd path_m, carried_m;
  draw_motion_and_noise(options, field_world, cap_axis, &rng, &simulation, &path_m);
  place_sensor(options, path_m, &simulation, &carried_m);
  const Eigen::Matrix3Xd mag_positions_m =
      magnetometer_positions(options, carried_m, &simulation);
  model_field(options, field_world, mag_positions_m, &simulation);
  write_raw(options, field_world, &simulation);

  add_outlier_bursts(options, &rng, &simulation);
  if (options.quantisation > 0.0) {
    const double q = options.quantisation;
    simulation.raw = (simulation.raw / q).array().round() * q;
  }
  if (options.inertial) simulate_inertial(options, &simulation);
  return simulation;
}

}  // namespace magcal
