#include "trajectory.h"

#include <algorithm>
#include <cassert>
#include <cmath>

namespace magcal::internal {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDegToRad = kPi / 180.0;

// kLevelVehicle's processes. The yaw rate's correlation time, s: a turn lasts a few
// seconds. Speed: mean times 1 + 0.25 tanh(x), x of correlation 10 s (slow changes of
// pace). Pitch and roll: max_tilt tanh(x), x of unit deviation and correlation 3 s, so
// each stays within the limit and uses most of it.
constexpr double kTurnCorrelation_s = 4.0;
constexpr double kSpeedVariation = 0.25;
constexpr double kSpeedCorrelation_s = 10.0;
constexpr double kTiltCorrelation_s = 3.0;

// Uniform over SO(3): a normalised 4-D Gaussian is uniform on the unit quaternions.
Eigen::Quaterniond random_rotation(std::mt19937_64& rng) {
  std::normal_distribution<double> normal(0.0, 1.0);
  Eigen::Quaterniond q(normal(rng), normal(rng), normal(rng), normal(rng));
  return q.normalized();
}

// Body-to-world rotation from yaw, pitch, roll (Z-Y-X, radians), world z up.
Eigen::Quaterniond from_euler(double yaw, double pitch, double roll) {
  return Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
         Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
         Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX());
}

// Unit direction within `half_angle` of `axis`, uniform in area on the cap.
Eigen::Vector3d random_in_cap(const Eigen::Vector3d& axis, double half_angle,
                              std::mt19937_64& rng) {
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  const double cos_min = std::cos(half_angle);
  const double z = cos_min + (1.0 - cos_min) * uniform(rng);
  const double phi = 2.0 * kPi * uniform(rng);
  const double s = std::sqrt(std::max(0.0, 1.0 - z * z));
  const Eigen::Vector3d local(s * std::cos(phi), s * std::sin(phi), z);
  return Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), axis) * local;
}

// Orientation of sample i of n (body to world) for the trajectories drawn sample by
// sample from the main stream. `field_world` is the unit world field, needed for kCap,
// whose cap is defined on the field directions.
Eigen::Quaterniond orientation(const SimulationOptions& options, std::int64_t i,
                               std::int64_t n, const Eigen::Vector3d& field_world,
                               const Eigen::Vector3d& cap_axis, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  switch (options.trajectory) {
    case Trajectory::kTumble:
      return random_rotation(rng);
    case Trajectory::kFigureEight: {
      // Hand-held figure-eight: yaw sweeps round while pitch and roll swing through
      // large angles at incommensurate rates, plus a little hand tremor.
      const double t =
          static_cast<double>(i) / static_cast<double>(std::max<std::int64_t>(n, 1));
      std::normal_distribution<double> tremor(0.0, 2.0 * kDegToRad);
      const double yaw = 2.0 * kPi * 7.0 * t + tremor(rng);
      const double pitch =
          85.0 * kDegToRad * std::sin(2.0 * kPi * 11.3 * t) + tremor(rng);
      const double roll = kPi * std::sin(2.0 * kPi * 5.7 * t) + tremor(rng);
      return from_euler(yaw, pitch, roll);
    }
    case Trajectory::kYawOnly: {
      const double tilt = options.max_tilt_deg * kDegToRad;
      const double yaw = 2.0 * kPi * uniform(rng);
      const double pitch = tilt * (2.0 * uniform(rng) - 1.0);
      const double roll = tilt * (2.0 * uniform(rng) - 1.0);
      return from_euler(yaw, pitch, roll);
    }
    case Trajectory::kUpperHemisphere: {
      // Body z within 90 degrees of world up (uniform in area), any heading.
      const Eigen::Vector3d body_z_world =
          random_in_cap(Eigen::Vector3d::UnitZ(), kPi / 2.0, rng);
      const Eigen::Quaterniond tilt =
          Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), body_z_world);
      const Eigen::Quaterniond spin(
          Eigen::AngleAxisd(2.0 * kPi * uniform(rng), Eigen::Vector3d::UnitZ()));
      return tilt * spin;
    }
    case Trajectory::kCap: {
      // Pick the body-frame field direction d in the cap, then an orientation with
      // R d = field_world, turned by a random angle about the field.
      const Eigen::Vector3d d =
          random_in_cap(cap_axis, options.cap_half_angle_deg * kDegToRad, rng);
      const Eigen::Quaterniond align = Eigen::Quaterniond::FromTwoVectors(d, field_world);
      const Eigen::Quaterniond about_field(
          Eigen::AngleAxisd(2.0 * kPi * uniform(rng), field_world));
      return about_field * align;
    }
    case Trajectory::kSmoothTumble:
    case Trajectory::kLevelVehicle:
      break;
  }
  assert(false && "not a sample-by-sample trajectory");
  return Eigen::Quaterniond::Identity();
}

// exp of a rotation vector (radians) as a unit quaternion.
Eigen::Quaterniond rotation_exp(const Eigen::Vector3d& rotation) {
  const double angle = rotation.norm();
  if (angle == 0.0) return Eigen::Quaterniond::Identity();
  return Eigen::Quaterniond(Eigen::AngleAxisd(angle, rotation / angle));
}

// The rotation vector of step k, Log(R_k^T R_k+1) (the body frame's; the same in the
// frames of k and k + 1, the step's axis being its own).
Eigen::Vector3d step_rotation(const std::vector<Eigen::Quaterniond>& body_to_world,
                              Eigen::Index k) {
  const auto s = static_cast<std::size_t>(k);
  const Eigen::AngleAxisd step(body_to_world[s].conjugate() * body_to_world[s + 1]);
  return step.axis() * step.angle();
}

// Time t_i + shift dt on a grid of n >= 2 samples as t_k + f dt: a sample k and
// f = 0 when it falls on one, else a step k in [0, n - 2] and the fraction f of it
// (outside [0, 1) beyond the ends).
struct Step {
  Eigen::Index k;
  double fraction;
};

Step locate(Eigen::Index i, Eigen::Index n, double shift) {
  const double whole = std::floor(shift);
  const Eigen::Index at = i + static_cast<Eigen::Index>(whole);
  if (shift == whole && at >= 0 && at < n) return {at, 0.0};
  const Eigen::Index k = std::clamp<Eigen::Index>(at, 0, n - 2);
  // Both parts exact.
  return {k, static_cast<double>(at - k) + (shift - whole)};
}

}  // namespace

std::mt19937_64 random_stream(std::uint64_t seed, RandomStream tag) {
  std::seed_seq sequence{static_cast<std::uint32_t>(seed),
                         static_cast<std::uint32_t>(seed >> 32),
                         static_cast<std::uint32_t>(tag)};
  return std::mt19937_64(sequence);
}

SmoothProcess::SmoothProcess(double sigma, double tau, double dt, std::mt19937_64* rng)
    : rho_(std::exp(-2.0 * dt / tau)) {
  assert(sigma >= 0.0 && tau > 0.0 && dt > 0.0);
  // Stationary start: the first stage has unit variance; the second, var (1 + rho^2) /
  // (1 + rho)^2 and covariance rho / (1 + rho) with the first.
  gain_ = sigma * (1.0 + rho_) / std::sqrt(1.0 + rho_ * rho_);
  inner_ = normal_(*rng);
  outer_ = rho_ / (1.0 + rho_) * inner_ + normal_(*rng) / (1.0 + rho_);
}

double SmoothProcess::next(std::mt19937_64* rng) {
  const double value = gain_ * outer_;
  outer_ = rho_ * outer_ + (1.0 - rho_) * inner_;
  inner_ = rho_ * inner_ + std::sqrt(1.0 - rho_ * rho_) * normal_(*rng);
  return value;
}

bool draws_independent_poses(Trajectory trajectory) {
  return trajectory == Trajectory::kTumble || trajectory == Trajectory::kYawOnly ||
         trajectory == Trajectory::kUpperHemisphere || trajectory == Trajectory::kCap;
}

Motion::Motion(const SimulationOptions& options, const Eigen::Vector3d& field_world,
               const Eigen::Vector3d& cap_axis, std::int64_t moving_samples)
    : options_(options),
      field_world_(field_world),
      cap_axis_(cap_axis),
      moving_samples_(moving_samples),
      dt_(1.0 / options.rate_hz),
      stream_(random_stream(options.seed, kTrajectoryStream)) {
  if (options.trajectory == Trajectory::kSmoothTumble) {
    orientation_ = random_rotation(stream_);
    // Per axis: the magnitude's RMS is sqrt(3) times an axis's.
    const double sigma = options.angular_rate_rms_radps / std::sqrt(3.0);
    for (int k = 0; k < 3; ++k) {
      processes_.emplace_back(sigma, options.angular_rate_correlation_s, dt_, &stream_);
    }
  } else if (options.trajectory == Trajectory::kLevelVehicle) {
    yaw_ = 2.0 * kPi * std::uniform_real_distribution<double>(0.0, 1.0)(stream_);
    processes_.emplace_back(options.vehicle_turn_rate_radps, kTurnCorrelation_s, dt_,
                            &stream_);
    processes_.emplace_back(1.0, kSpeedCorrelation_s, dt_, &stream_);
    processes_.emplace_back(1.0, kTiltCorrelation_s, dt_, &stream_);
    processes_.emplace_back(1.0, kTiltCorrelation_s, dt_, &stream_);
  }
}

void Motion::next(std::mt19937_64* rng, Eigen::Quaterniond* body_to_world,
                  Eigen::Vector3d* path_m) {
  switch (options_.trajectory) {
    case Trajectory::kSmoothTumble:
      *body_to_world = orientation_;
      *path_m = Eigen::Vector3d::Zero();
      next_smooth_tumble();
      break;
    case Trajectory::kLevelVehicle:
      next_level_vehicle();
      *body_to_world = orientation_;
      *path_m = path_m_;
      break;
    default:
      *body_to_world =
          orientation(options_, index_, moving_samples_, field_world_, cap_axis_, *rng);
      *path_m = Eigen::Vector3d::Zero();
      break;
  }
  ++index_;
}

void Motion::next_smooth_tumble() {
  Eigen::Vector3d rate_body;
  for (int k = 0; k < 3; ++k) rate_body(k) = processes_[k].next(&stream_);
  // The body rate turns the body frame: R_i+1 = R_i exp(w dt).
  orientation_ = (orientation_ * rotation_exp(rate_body * dt_)).normalized();
}

// The vehicle's state at this sample, then one step along its path: yaw and position
// integrate the yaw rate and the speed (the path is horizontal: a tilt does not lift
// it).
void Motion::next_level_vehicle() {
  const double yaw_rate = processes_[0].next(&stream_);
  const double speed = options_.vehicle_speed_mps *
                       (1.0 + kSpeedVariation * std::tanh(processes_[1].next(&stream_)));
  const double tilt = options_.max_tilt_deg * kDegToRad;
  const double pitch = tilt * std::tanh(processes_[2].next(&stream_));
  const double roll = tilt * std::tanh(processes_[3].next(&stream_));
  if (index_ > 0) {
    path_m_ += speed * dt_ * Eigen::Vector3d(std::cos(yaw_), std::sin(yaw_), 0.0);
    yaw_ += yaw_rate * dt_;
  }
  orientation_ = from_euler(yaw_, pitch, roll);
}

std::vector<bool> dwell_schedule(double fraction, int attitudes, std::int64_t n) {
  assert(fraction >= 0.0 && fraction < 1.0 && attitudes >= 1 && n >= 0);
  std::vector<bool> held(static_cast<std::size_t>(n), false);
  const std::int64_t k = attitudes;
  const std::int64_t dwelling =
      std::min<std::int64_t>(std::llround(fraction * static_cast<double>(n)),
                             std::max<std::int64_t>(0, n - k - 1));
  if (dwelling <= 0) return held;
  const std::int64_t moving = n - dwelling;
  // Hold h follows moving sample floor((h + 1) moving / (k + 1)): k + 1 moving stretches
  // of nearly equal length around k holds of nearly equal length.
  std::int64_t out = 0;
  std::int64_t hold = 0;
  for (std::int64_t j = 0; j < moving; ++j) {
    ++out;  // moving sample j
    if (hold < k && j == (hold + 1) * moving / (k + 1)) {
      const std::int64_t length = (hold + 1) * dwelling / k - hold * dwelling / k;
      for (std::int64_t c = 0; c < length; ++c)
        held[static_cast<std::size_t>(out++)] = true;
      ++hold;
    }
  }
  assert(out == n);
  return held;
}

Eigen::Matrix3Xd hand_wander(const SimulationOptions& options, std::int64_t n) {
  Eigen::Matrix3Xd wander = Eigen::Matrix3Xd::Zero(3, n);
  if (options.wander_m <= 0.0) return wander;
  std::mt19937_64 stream = random_stream(options.seed, kWanderStream);
  std::vector<SmoothProcess> axes;
  for (int k = 0; k < 3; ++k) {
    axes.emplace_back(options.wander_m, options.wander_correlation_s,
                      1.0 / options.rate_hz, &stream);
  }
  for (Eigen::Index i = 0; i < n; ++i) {
    for (int k = 0; k < 3; ++k) wander(k, i) = axes[k].next(&stream);
  }
  return wander;
}

Eigen::Matrix3Xd body_rates(const std::vector<Eigen::Quaterniond>& body_to_world,
                            double dt) {
  const auto n = static_cast<Eigen::Index>(body_to_world.size());
  Eigen::Matrix3Xd rates = Eigen::Matrix3Xd::Zero(3, n);
  if (n < 2) return rates;
  Eigen::Vector3d before = step_rotation(body_to_world, 0) / dt;
  rates.col(0) = before;
  for (Eigen::Index i = 1; i + 1 < n; ++i) {
    const Eigen::Vector3d after = step_rotation(body_to_world, i) / dt;
    rates.col(i) = 0.5 * (before + after);
    before = after;
  }
  rates.col(n - 1) = before;
  return rates;
}

std::vector<Eigen::Quaterniond> orientations_at(
    const std::vector<Eigen::Quaterniond>& body_to_world, double shift) {
  const auto n = static_cast<Eigen::Index>(body_to_world.size());
  if (n < 2) return body_to_world;
  std::vector<Eigen::Quaterniond> shifted(body_to_world.size());
  for (Eigen::Index i = 0; i < n; ++i) {
    const Step step = locate(i, n, shift);
    const Eigen::Quaterniond& start = body_to_world[static_cast<std::size_t>(step.k)];
    shifted[static_cast<std::size_t>(i)] =
        step.fraction == 0.0
            ? start
            : Eigen::Quaterniond(
                  start *
                  rotation_exp(step.fraction * step_rotation(body_to_world, step.k)))
                  .normalized();
  }
  return shifted;
}

Eigen::Matrix3Xd columns_at(const Eigen::Matrix3Xd& values, double shift) {
  const Eigen::Index n = values.cols();
  if (n < 2) return values;
  Eigen::Matrix3Xd shifted(3, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const Step step = locate(i, n, shift);
    shifted.col(i) = step.fraction == 0.0
                         ? Eigen::Vector3d(values.col(step.k))
                         : Eigen::Vector3d(values.col(step.k) +
                                           step.fraction * (values.col(step.k + 1) -
                                                            values.col(step.k)));
  }
  return shifted;
}

Eigen::Matrix3Xd specific_force(const std::vector<Eigen::Quaterniond>& body_to_world,
                                const Eigen::Matrix3Xd& positions_m, double dt,
                                double gravity, bool at_rest) {
  const Eigen::Index n = positions_m.cols();
  Eigen::Matrix3Xd acceleration = Eigen::Matrix3Xd::Zero(3, n);
  if (!at_rest && n >= 3) {
    for (Eigen::Index i = 1; i + 1 < n; ++i) {
      acceleration.col(i) =
          (positions_m.col(i + 1) - 2.0 * positions_m.col(i) + positions_m.col(i - 1)) /
          (dt * dt);
    }
    acceleration.col(0) = acceleration.col(1);
    acceleration.col(n - 1) = acceleration.col(n - 2);
  }
  Eigen::Matrix3Xd force(3, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    force.col(i) = body_to_world[static_cast<std::size_t>(i)].conjugate() *
                   (acceleration.col(i) + gravity * Eigen::Vector3d::UnitZ());
  }
  return force;
}

}  // namespace magcal::internal
