// Joint maximum-likelihood calibration with gravity as a second reference (issue 13).
//
// Model (calibration.h's, with the alignment of issue 13):
//   h_i = R W (m_i - b)
//   m_i  raw magnetometer sample, raw units, magnetometer frame;
//   b    hard-iron offset (subtracted), raw units;
//   W    symmetric positive-definite soft iron, scaled here to a UNIT field: |h| = 1
//        (the caller rescales W by the field strength it reports);
//   R    rotation from the magnetometer's frame to the accelerometer's (body) frame,
//        v_accel = R v_mag: the misalignment, which the magnitude alone cannot see.
// W is symmetric for the reason calibration.h gives: any A = R W factors uniquely into
// a rotation and a symmetric positive-definite matrix (polar decomposition), so R W is
// every linear calibration and R alone carries the rotation.
//
// Sign convention of the dip: down_i = -a_i / |a_i| is "down" in the accelerometer
// frame (an accelerometer at rest reads +g along up), and
//   sin(dip) = (h_i / |h_i|) . down_i,
// so dip > 0 when the field points below the horizon (the northern hemisphere), the
// same sign as the World Magnetic Model's inclination and SimulationOptions::
// inclination_deg.
//
// Residuals, each divided by its own predicted standard deviation at the current
// estimate (a Sampson distance: the first-order orthogonal distance of errors in
// variables) and multiplied by sqrt(w_i):
//   magnitude, every sample:       r_i = |h_i| - (1 + c_i),
//     sigma_i = sigma_m |W h^_i| (the noise on m is isotropic, sigma_m per axis), and
//     c_i = sigma_m^2 (tr(W W) - |W h^_i|^2) / (2 |h_i|) the noise's bias of |h|
//     (second order; evaluated at the start);
//   dip, quasi-static samples:     d_i = h^_i . down_i - (1 + V_i) sin(dip),
//     sigma_d,i^2 = sigma_m^2 |W R^T P_h down_i|^2 / |h_i|^2
//                 + sigma_a^2 |P_down h^_i|^2 / |a_i|^2,
//     P_x = I - x^ x^T, sigma_a the accelerometer's white noise per axis, and
//     V_i = sigma_m^2 (tr(W W) - |W R^T h^_i|^2) / (2 |h_i|^2) + sigma_a^2 / |a_i|^2
//     the noise's variance per tangent axis of h^ and of down (evaluated at the start).
// The dip's second order (V_i): with c = h^ . down, noise shrinks E[c] to
// sin(dip) (1 - V), and the weights 1 / sigma_d^2, which go as 1 / (1 - c^2) of the
// noisy c, raise the weighted mean by 2 sin(dip) V (their covariance with c): the mean
// the fit matches is sin(dip) (1 + V). Without the term the dip came out +0.66 (level)
// to +1.34 (sphere) of its standard deviation high over 200 trials, a bias that grows
// as sigma sqrt(n) (tests/gravity_fit_crlb_test.cc; docs/gravity.md).
// Dividing by sigma(theta) inside the cost, not by a constant, matters: with constant
// weights the fit gains by shrinking the horizontal field (that shrinks the noise's
// share of d_i), a pull towards the degenerate solution below that biased the dip by
// 0.2-0.9 deg and the heading by 5-10x its prediction on level-only data.
// docs/gravity.md has the derivation, the Cramer-Rao bound and the guard.
//
// Static: | |a_i| - g | < static_accel_tolerance and, when a gyroscope is given,
// |omega_i| < static_rate_tolerance. Non-static samples keep their magnitude residual.
//
// Degeneracy guard. With the dip free, mapping every field sample close to the gravity
// axis (dip -> +-90 deg, the horizontal components collapsed) satisfies every dip
// residual; only the magnitude residuals oppose it, and on level-only data they oppose
// it weakly. The guard:
//   - a known inclination (from the World Magnetic Model) fixes the dip: the trivial
//     solution then violates every dip residual;
//   - otherwise |dip| <= max_abs_dip_deg (80) as a bound in the solver, and a solution
//     on the bound is refused as degenerate (kDegenerate), as is one whose horizontal
//     field, seen in the body frame about down, does not turn (the heading spread),
//     or whose W is no longer positive definite, or whose R turned by more than
//     max_misalignment_deg (the frame turned over).
// Consistency (model choice): the dip term holds only where the dip is one number over
// the samples. The statistic dip_chi2 = mean_i (d_i / sigma_d,i)^2 over the static
// samples is about 1 (within a few sqrt(2 / n)) when it does; above
// 1 + max(consistency_sigmas sqrt(2 / n), min_dip_excess) the fit says so (kInconsistent)
// and the caller falls back to the magnitude-only fit (a field that varies with position,
// a lab, steel nearby, or motion accelerations in the samples taken as static).
//
// Noise. sigma_m and sigma_a default to estimates from second differences of the raw
// samples (the static samples for sigma_a): x_i+1 - 2 x_i + x_i-1 cancels any motion
// that is linear over two sample periods and has variance 6 sigma^2 per axis; the
// median of its squared norm over 6 sigma^2 is chi-square(3)'s median 2.366. That
// needs a log sampled fast against its motion (every real log at >= 10 Hz); give them
// for data drawn as independent poses.
#ifndef MAGCAL_SRC_GRAVITY_FIT_H_
#define MAGCAL_SRC_GRAVITY_FIT_H_

#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "ellipsoid.h"
#include "magcal/fit.h"

namespace magcal::internal {

struct GravityFitOptions {
  // Gravity, m/s^2 (the accelerometer must be in m/s^2). Standard gravity.
  double gravity_mps2 = 9.80665;
  // | |a| - g | below which a sample may be static, m/s^2. 0.05: a lateral acceleration
  // of 1 m/s^2 (a 6 deg error in down) already lifts |a| by 0.05.
  double static_accel_tolerance_mps2 = 0.05;
  // |omega| below which a sample may be static, rad/s (with a gyroscope). 0.2 (11 deg/s):
  // a vehicle at 1 m/s turning at it feels 0.2 m/s^2 (1.2 deg in down), a device turned
  // in place nothing; it includes the gyroscope's bias, which the fit does not estimate.
  double static_rate_tolerance_radps = 0.2;
  // Known inclination (dip), degrees, positive below the horizon (World Magnetic Model);
  // NaN = estimate it. Fixing it makes the degenerate solution impossible.
  double known_inclination_deg = std::numeric_limits<double>::quiet_NaN();
  // Bound on the estimated |dip|, degrees. 80: beyond the field of every inhabited place
  // outside the polar regions; a solution on the bound is refused as degenerate.
  double max_abs_dip_deg = 80.0;
  // Magnetometer white noise per axis, raw units; 0 = estimate (second differences).
  double mag_noise_sigma = 0.0;
  // Accelerometer white noise per axis, m/s^2; 0 = estimate (second differences of
  // consecutive static samples).
  double accel_noise_mps2 = 0.0;
  // The dip term is inconsistent when dip_chi2 > 1 + consistency_sigmas sqrt(2 / n)
  // (n static samples): chi-square(n) / n has mean 1 and spread sqrt(2 / n) for white
  // noise as modelled, so 3 is a 0.1 % false alarm. Model error in the dip (a field
  // varying with position, motion the static thresholds let through) raises it.
  double consistency_sigmas = 3.0;
  // ... and dip_chi2 > 1 + min_dip_excess: an excess variance of 10 % of the noise
  // widens the prediction by 5 %, below what matters, while with n = 13000 samples the
  // statistical limit alone (1.037) fires on the second-order terms of an exact model.
  double min_dip_excess = 0.1;
  // Largest misalignment believed, degrees: a rotation beyond it is a fit that turned
  // the frame over, not a sensor mounted askew. 20: well beyond any board's tolerance,
  // and an axis swap is not a misalignment (docs/model.md).
  double max_misalignment_deg = 20.0;
  // Fewest static samples for the dip term. 50: the statistic's spread is then 0.2.
  std::int64_t min_static_samples = 50;
  // Least circular variance (1 - |mean of unit vectors|) of the static samples' field
  // headings about down, in the body frame. 0.2: the heading turns through about 100 deg
  // or more; less cannot separate the misalignment from the offset.
  double min_heading_spread = 0.2;
  // Robust loss on the scaled residuals (in standard deviations) and its scale.
  Loss loss = Loss::kNone;
  double loss_scale = 3.0;
  int max_iterations = 100;
  int num_threads = 2;  // the machine has 2 cores
  // Time blocks of the block sandwich (structure correlated in time) and the z from
  // which it counts fully: UncertaintyOptions' time_blocks and significance (50, 3).
  int time_blocks = 50;
  double structure_significance = 3.0;

  // False, with the reason in *error (may be null), for a non-positive gravity or
  // tolerance, a known inclination outside [-90, 90], max_abs_dip_deg outside (0, 90),
  // negative noise, consistency_sigmas <= 0, min_dip_excess < 0, max_misalignment_deg
  // outside (0, 180], min_static_samples < 1, a heading spread outside [0, 1), a
  // non-positive loss scale, fewer than 1 iteration or thread, fewer than 2 time blocks
  // or a significance not above 1.
  bool Validate(std::string* error) const;
};

enum class GravityFitStatus {
  kOk,                // the joint fit holds: use b, W, R and the dip
  kInvalidInput,      // sizes, NaN in the magnetometer, an invalid start or options
  kTooFewStatic,      // fewer than min_static_samples static samples
  kNoConvergence,     // the solver stopped at the iteration cap or failed
  kDegenerate,        // the guard: dip on its bound, heading spread lost, W not SPD
  kPoorlyDetermined,  // the information matrix is singular: no covariance
  kInconsistent,      // dip_chi2 too large for its noise: the dip varies; fall back
};

const char* to_string(GravityFitStatus status);

struct GravityFitResult {
  GravityFitStatus status = GravityFitStatus::kInvalidInput;
  std::string message;  // one sentence a user can act on; empty when kOk
  // Whether the caller may use the dip term (status == kOk). When false after a solve
  // (kInconsistent, kDegenerate) the estimates below are those of the refused solution,
  // for the report only.
  bool dip_consistent = false;

  Eigen::Vector3d offset = Eigen::Vector3d::Zero();         // b, raw units
  Eigen::Matrix3d soft_iron = Eigen::Matrix3d::Identity();  // W, unit field per raw unit
  Eigen::Matrix3d alignment = Eigen::Matrix3d::Identity();  // R: mag -> accel frame
  double dip_rad = 0.0;    // estimated or the known inclination
  bool dip_fixed = false;  // the known inclination was used

  // Covariance of the parameters' errors, in the order
  //   (b_x, b_y, b_z, W_xx, W_xy, W_xz, W_yy, W_yz, W_zz, rx, ry, rz, dip)
  // with r the rotation-vector error of R in the accelerometer frame (R_est = exp(r) R)
  // and dip in radians; 13 x 13, the dip's row and column zero when it is fixed. From
  // the Gauss-Newton information at the solution (white noise as modelled).
  Eigen::MatrixXd covariance;
  // Predicted RMS heading error the parameters' uncertainty adds, degrees, over the
  // static samples' attitudes (the heading of h about down: level use).
  double predicted_heading_error_deg = 0.0;
  // The covariance with the residual's structure correlated in time: the time-block
  // sandwich C (sum_b g_b g_b^T) C B / (B - 13) of the scores g_b over time_blocks
  // blocks, taken in proportion to its significance (ramp() of residual_structure.h:
  // none below 1 standard error of its white-noise scatter sqrt(2 / (B - 13)), all from
  // structure_significance up), `covariance` otherwise; its heading figure as above.
  // The sandwich also holds the weights' effect (w_i^2 against w_i in the information).
  Eigen::MatrixXd structured_covariance;
  double predicted_heading_error_structured_deg = 0.0;
  // The sandwich's size against the white covariance's, in standard errors (z).
  double time_structure_z = 0.0;

  // Consistency of the dip term: mean (d_i / sigma_d,i)^2 over the static samples (1
  // for white noise as modelled), and the RMS of d_i against its predicted RMS.
  double dip_chi2 = 0.0;
  double dip_chi2_limit = 0.0;  // above it: kInconsistent (GravityFitOptions)
  double dip_residual_rms = 0.0;
  double dip_predicted_rms = 0.0;
  // RMS of |h_i| - 1 over all samples at the solution (unit field).
  double magnitude_residual_rms = 0.0;
  double mag_noise_sigma = 0.0;   // used, raw units (given or estimated)
  double accel_noise_mps2 = 0.0;  // used, m/s^2
  double heading_spread = 0.0;    // circular variance of the static headings
  std::int64_t static_samples = 0;
  int iterations = 0;
  std::string report;  // Ceres' brief report of the last solve

  bool ok() const { return status == GravityFitStatus::kOk; }
  // One line: status, static count, dip, misalignment angle, chi2, predicted heading.
  std::string BriefReport() const;
};

// The static samples (true) of accel (3 x N, m/s^2, NaN where missing) and gyro (3 x N
// rad/s, or 3 x 0 when there is none) by the options' tolerances.
std::vector<bool> static_samples(const Eigen::Ref<const Eigen::Matrix3Xd>& accel,
                                 const Eigen::Ref<const Eigen::Matrix3Xd>& gyro,
                                 const GravityFitOptions& options);

// White noise per axis of a 3 x N series from second differences of consecutive kept
// columns (keep empty = all): sqrt(median |x_i+1 - 2 x_i + x_i-1|^2 / (6 * 2.366)). 0
// when fewer than 3 consecutive kept columns exist.
double second_difference_sigma(const Eigen::Ref<const Eigen::Matrix3Xd>& series,
                               const std::vector<bool>& keep);

// The joint fit from a magnitude-only start (the raw-space ellipsoid, ellipsoid.h: W =
// M^-1 at unit field), R = I and the start's mean dip. raw and accel are 3 x N, gyro
// 3 x N or 3 x 0, weights N non-negative (e.g. the direction balance; all ones for time
// weighting). Failures of the data come back as a status and a message, never a throw.
GravityFitResult fit_with_gravity(const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
                                  const Eigen::Ref<const Eigen::Matrix3Xd>& accel,
                                  const Eigen::Ref<const Eigen::Matrix3Xd>& gyro,
                                  const Eigen::Ref<const Eigen::VectorXd>& weights,
                                  const Ellipsoid& start,
                                  const GravityFitOptions& options);

}  // namespace magcal::internal

#endif  // MAGCAL_SRC_GRAVITY_FIT_H_
