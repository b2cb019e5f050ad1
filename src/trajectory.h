// The simulator's motion (simulate.h): orientations, the sensor's path, the dwell
// schedule and what an accelerometer and a gyroscope read along them.
#ifndef MAGCAL_SRC_TRAJECTORY_H_
#define MAGCAL_SRC_TRAJECTORY_H_

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <random>
#include <vector>

#include "magcal/simulate.h"

namespace magcal::internal {

// The random streams of a simulation besides its main one (std::mt19937_64(seed): the
// independent-pose trajectories, the figure-eight, the noise and the outliers).
enum RandomStream : std::uint64_t {
  kTrajectoryStream = 1,  // kSmoothTumble, kLevelVehicle
  kWanderStream,          // hand_wander()
  kGradientStream,        // the gradient's shape
  kDisturbanceStream,     // the disturbance
  kInertialStream,        // accelerometer and gyroscope noise
};

// A random stream of its own for one part of a simulation, from the seed and a tag, so
// that turning one scenario on leaves the others' draws as they were.
std::mt19937_64 random_stream(std::uint64_t seed, RandomStream tag);

// A stationary, zero-mean Gaussian process sampled every dt: white noise through two
// first-order low-passes of time constant tau / 2. Its standard deviation is `sigma`
// and the integral of its autocorrelation (1 + |t|/(tau/2)) exp(-|t|/(tau/2)) is tau;
// unlike a first-order (Ornstein-Uhlenbeck) process its path is smooth, so the
// derivative of an angle or a speed it drives is continuous. Preconditions: sigma >= 0,
// tau > 0, dt > 0.
class SmoothProcess {
 public:
  SmoothProcess(double sigma, double tau, double dt, std::mt19937_64* rng);
  double next(std::mt19937_64* rng);

 private:
  double rho_;    // exp(-dt / (tau / 2)), the pole of each stage
  double gain_;   // output scale giving standard deviation sigma
  double inner_;  // first stage, unit variance
  double outer_;  // second stage, variance (1 + rho^2) / (1 + rho)^2
  std::normal_distribution<double> normal_;
};

// True for the trajectories that draw an independent orientation per sample (tumble,
// yaw-only, upper-hemisphere, cap): poses at rest, to an accelerometer and a gyroscope.
bool draws_independent_poses(Trajectory trajectory);

// The trajectory's moving samples, one after another.
class Motion {
 public:
  // `field_world`: unit world field (kCap's cap is on the field directions); `cap_axis`:
  // kCap's centre in the body frame; `moving_samples`: how many next() will give (the
  // figure-eight spreads its loops over them).
  Motion(const SimulationOptions& options, const Eigen::Vector3d& field_world,
         const Eigen::Vector3d& cap_axis, std::int64_t moving_samples);
  // The next sample's body-to-world orientation and the path's point (world frame, m;
  // zero for the hand-held trajectories, whose wander hand_wander() gives). The
  // independent-pose trajectories and the figure-eight draw from `rng`, the
  // simulation's main stream, exactly as they always have; the smooth ones draw from
  // streams of their own.
  void next(std::mt19937_64* rng, Eigen::Quaterniond* body_to_world,
            Eigen::Vector3d* path_m);

 private:
  void next_smooth_tumble();
  void next_level_vehicle();

  const SimulationOptions& options_;
  Eigen::Vector3d field_world_;
  Eigen::Vector3d cap_axis_;
  std::int64_t moving_samples_;
  std::int64_t index_ = 0;
  double dt_;
  std::mt19937_64 stream_;
  std::vector<SmoothProcess> processes_;  // rate x, y, z; or yaw rate, speed, pitch, roll
  Eigen::Quaterniond orientation_ = Eigen::Quaterniond::Identity();
  Eigen::Vector3d path_m_ = Eigen::Vector3d::Zero();
  double yaw_ = 0.0;
};

// N flags, true where a sample holds the attitude of the sample before: about
// `fraction` of n in `attitudes` holds of (nearly) equal length, evenly spaced between
// moving stretches, each holding the moving sample before it. At least attitudes + 1
// samples stay moving; all n move when that leaves nothing to hold.
std::vector<bool> dwell_schedule(double fraction, int attitudes, std::int64_t n);

// 3 x n: the hand's smooth wander (options.wander_m per axis) at the sample times.
Eigen::Matrix3Xd hand_wander(const SimulationOptions& options, std::int64_t n);

// The motion between the samples: the body turns at a constant body rate from one
// orientation to the next, w_k = Log(R_k^T R_k+1) / dt (the geodesic, as a slerp), and
// before the first sample and after the last at the rate of the step next to it.

// 3 x n body rates, rad/s, at the sample times: the mean of the rates of the steps
// either side, (w_i-1 + w_i) / 2, the central difference (w_0 and w_n-2 at the ends;
// zero for n < 2). The rate of the motion above at t_i to second order in dt, so that
// integrating it by the trapezoid rule over the time column gives the orientations
// back without a shift in time.
Eigen::Matrix3Xd body_rates(const std::vector<Eigen::Quaterniond>& body_to_world,
                            double dt);

// The orientations of the motion above at the times t_i + shift dt, for every sample i
// (shift in sample periods, any sign): R_k Exp(f w_k dt) with k = i + floor(shift)
// (within [0, n - 2]) and f = i + shift - k. A whole shift gives the samples themselves
// (f = 0), extrapolated at the ends. n < 2: the samples as they are.
std::vector<Eigen::Quaterniond> orientations_at(
    const std::vector<Eigen::Quaterniond>& body_to_world, double shift);

// The columns of `values` (3 x n, one per sample time) at t_i + shift dt, linearly
// interpolated between neighbours and extrapolated from the end step beyond the ends,
// as orientations_at().
Eigen::Matrix3Xd columns_at(const Eigen::Matrix3Xd& values, double shift);

// 3 x n body-frame specific force, m/s^2: R^T (p'' + g z), p'' the positions' second
// difference over dt (the ends repeat their neighbours'); R^T g z alone with `at_rest`.
Eigen::Matrix3Xd specific_force(const std::vector<Eigen::Quaterniond>& body_to_world,
                                const Eigen::Matrix3Xd& positions_m, double dt,
                                double gravity, bool at_rest);

}  // namespace magcal::internal

#endif  // MAGCAL_SRC_TRAJECTORY_H_
