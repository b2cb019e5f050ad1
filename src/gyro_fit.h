// The gyroscope-aided fit (docs/gyroscope.md): the magnitude-only model h = W (m - b)
// with a second kind of equation. Between two samples i, j about a second apart the
// calibrated field turns by the rotation the gyroscope measured,
//   W (m_j - b) = turn_ij W (m_i - b)      (gyro_pairs.h, gyro_fit_cost.h),
// which holds whatever the field's strength where the device was: a field that varies
// over the volume the device moves in, which biases every magnitude-only fit, changes
// only by what the device moved in that second. The fit estimates b and W with the
// gyroscope's bias beta and the magnetometer's timing offset delta against the
// gyroscope.
//
// Estimator: least squares of the magnitude rows (the first-order orthogonal distance,
// direction-balanced as the magnitude-only fit) and the rotation rows, each kind divided
// by its own RMS: the two noise levels are re-estimated from the residuals after each
// solve (variance components), the pairs re-integrated at the new bias, outer_rounds
// times. Each kind's RMS holds its model error as well as its noise, so a magnitude
// disturbed by a varying field counts for less against a gyroscope that agrees with
// the magnetometer. A Huber loss at loss_scale of those RMS on every row bounds the
// pull of a saturated gyroscope or a jolt.
//
// Covariance: the time-block sandwich of the rows' scores (both kinds in the block of
// their first sample) about the information, as gravity_fit.h's.
#ifndef MAGCAL_SRC_GYRO_FIT_H_
#define MAGCAL_SRC_GYRO_FIT_H_

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "ellipsoid.h"
#include "gyro_pairs.h"

namespace magcal::internal {

struct GyroFitOptions {
  GyroPairOptions pairs;
  // Largest |delta| believed, s (GyroscopeOptions::max_delay_s).
  double max_delay_s = 0.1;
  // Most samples in the magnitude rows: beyond it every k-th, weighted k. 100,000: past
  // it the white noise's share of the error is below 0.05 deg on a MEMS magnetometer,
  // far below the model error the gyroscope is there for, and the stage's time stays
  // that of 10^5 samples.
  std::int64_t max_magnitude_samples = 100000;
  // Fewest pairs. 100: the 13 parameters then have 300 rotation rows.
  std::int64_t min_pairs = 100;
  // Least RMS rotation angle of the pairs, degrees. 5: below it the rotation rows hold
  // the gyroscope's noise and bias, not the device's turning (a log held still).
  double min_rms_turn_deg = 5.0;
  // Solves, each after re-estimating the two noise levels and re-integrating the pairs.
  // 2: a third moves the BROAD trials' fits by under 0.002 deg.
  int outer_rounds = 2;
  double loss_scale = 3.0;  // Huber, in each kind's RMS
  // The rotation rows must explain the field's turning: their RMS at most this fraction
  // of the RMS change of the calibrated field between a pair's samples. 0.2: the
  // gyroscope then explains 96 % of it (the BROAD trials' 0.04, a gyroscope 5 % off in
  // scale 0.05); gyroscope axes that are not the magnetometer's, a wrong unit or time
  // column leave most of it.
  double max_unexplained = 0.2;
  int max_iterations = 100;
  int num_threads = 2;
  int time_blocks = 50;  // of the sandwich (UncertaintyOptions::time_blocks)

  // False, with the reason, for non-positive or non-finite values, fewer than one
  // round, iteration or thread, fewer than 2 time blocks or min_pairs < 1.
  bool Validate(std::string* error) const;
};

enum class GyroFitStatus {
  kOk,
  kInvalidInput,   // sizes, a time column that does not increase, invalid options
  kTooFewPairs,    // fewer than min_pairs pairs, or they hardly turn
  kNoConvergence,  // the solver failed
  kDegenerate,     // W not positive definite, |delta| beyond its bound, no covariance
  kInconsistent,   // the gyroscope's rotations do not explain the field's
                   // (max_unexplained)
};

const char* to_string(GyroFitStatus status);

struct GyroFitResult {
  GyroFitStatus status = GyroFitStatus::kInvalidInput;
  std::string message;  // one sentence a user can act on; empty when kOk

  Eigen::Vector3d offset = Eigen::Vector3d::Zero();         // b, raw units
  Eigen::Matrix3d soft_iron = Eigen::Matrix3d::Identity();  // W at unit field
  double delay_s = 0.0;                                     // delta
  Eigen::Vector3d bias_radps = Eigen::Vector3d::Zero();     // beta

  // The time-block sandwich covariance of (b, W upper 6, delta, beta): 13 x 13. It
  // holds the errors that vary over the log, not a constant one (a gyroscope's scale
  // error, the magnitude's structure that both kinds of rows share): gyro_choice.h.
  Eigen::MatrixXd covariance;
  double magnitude_sigma = 0.0;  // RMS of the magnitude rows' distance, raw units
  double rotation_sigma = 0.0;   // RMS per axis of the rotation rows, unit field
  double change_rms = 0.0;       // RMS per axis of v_j - v_i over the pairs, unit field
  std::int64_t pairs = 0;
  double rms_turn_deg = 0.0;  // RMS rotation angle of the pairs
  int iterations = 0;         // over all solves
  std::string report;         // Ceres' brief report of the last solve

  bool ok() const { return status == GyroFitStatus::kOk; }
};

// The fit from a magnitude-only start (the raw-space ellipsoid, ellipsoid.h: W = M^-1 at
// unit field), beta = 0 and delta = 0 (the solves move them). raw and
// gyro (rad/s, NaN where missing) are 3 x N, time_s and weights N (weights: the
// direction balance, 0 for samples left out). Failures come back as a status and a
// message, never a throw.
GyroFitResult fit_with_gyro(const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
                            const Eigen::Ref<const Eigen::Matrix3Xd>& gyro,
                            const std::vector<double>& time_s,
                            const Eigen::Ref<const Eigen::VectorXd>& weights,
                            const Ellipsoid& start, const GyroFitOptions& options);

}  // namespace magcal::internal

#endif  // MAGCAL_SRC_GYRO_FIT_H_
