// Real recordings with optical ground truth (BROAD, ../shared/data/real), and the
// figures issue 12 judges a calibration by on them.
//
// The evaluation: a trial's magnetometer output is already (factory) calibrated, m_true.
// A known distortion is drawn and applied, m_d = S m_true + b, so that the true
// calibration is W = S^-1 with offset b (magcal's model h = W (m - b), calibration.h).
// A method calibrates m_d; its estimate h_est = W_est (m_d - b_est) is compared with
// m_true under the optical attitude R(q) (body to ENU world): the heading error the
// calibration adds is the RMS over the samples with an optical quaternion of
//   wrap_to_pi(heading(R(q) h_est) - heading(R(q) m_true)),
//   heading(e) = atan2(e.x, e.y)   (ENU: x east, y north; the world field's azimuth).
// Only directions matter: a calibration that scales h is not penalised.
//
// World spread (the check against the optical truth itself, no m_true needed): the RMS
// angle of R(q) h_i / |h_i| from their mean world direction, and the RMS of their
// headings about the mean heading. A perfect sensor in a uniform field gives 0; the
// factory calibration of the BROAD trials gives about 1.5 deg (3-D) on their own, so two
// calibrations compare by how much they add to it.
//
// Nothing here needs GoogleTest: bench/real_trials.cc uses it too.
#ifndef MAGCAL_TESTS_SUPPORT_REAL_TRIAL_H_
#define MAGCAL_TESTS_SUPPORT_REAL_TRIAL_H_

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include "magcal/calibration.h"
#include "magcal/samples.h"
#include "magcal/simulate.h"

namespace magcal::test_support {

// One recording: N samples at the IMU's rate, every column in the sensor (body) frame.
struct RealTrial {
  std::string name;            // e.g. "broad_trial02", or the file's stem
  std::vector<double> time_s;  // t_s, seconds from the start
  Eigen::Matrix3Xd acc_mps2;   // accelerometer, m/s^2
  Eigen::Matrix3Xd gyr_radps;  // gyroscope, rad/s
  Eigen::Matrix3Xd mag_uT;     // magnetometer, uT (factory calibrated: m_true)
  // Optical attitude: rotates body vectors to the ENU world frame, normalised. Valid
  // only where has_attitude[i]; the optical tracking lost the body elsewhere (all four
  // coefficients NaN in the file) and the entry is the identity.
  std::vector<Eigen::Quaterniond> body_to_enu;
  std::vector<bool> has_attitude;
  std::vector<int> movement;  // the dataset's 0/1 movement flag

  Eigen::Index size() const { return mag_uT.cols(); }
  // Number of samples with an optical attitude.
  Eigen::Index attitude_count() const;
};

enum class TrialStatus {
  kOk,         // loaded
  kAbsent,     // the folder or file does not exist: a test skips with the message
  kMalformed,  // present but unreadable or malformed: the message names line and field
};

struct TrialLoad {
  TrialStatus status = TrialStatus::kAbsent;
  std::string message;  // empty when kOk
  bool ok() const { return status == TrialStatus::kOk; }
};

// The two BROAD trials of issue 12, decimated by 4 (the *_imu_dec4.csv files).
enum class BroadTrial {
  k02SlowRotation,  // broad_trial02: 13310 samples, slow rotations
  k21FastCombined,  // broad_trial21: 13403 samples, fast combined motion
};

// "broad_trial02" / "broad_trial21".
const char* to_string(BroadTrial trial);
// The file of the trial relative to the real-data folder, e.g.
// "broad_trial02/02_undisturbed_slow_rotation_B_imu_dec4.csv".
std::string relative_path(BroadTrial trial);
// Rows in the trial's file (header excluded): 13310 and 13403.
std::int64_t expected_rows(BroadTrial trial);

// The real-data folder: <repository>/../shared/data/real, from the compile definition
// MAGCAL_REAL_DATA_DIR (tests/CMakeLists.txt; a cache variable, so a worktree elsewhere
// passes -DMAGCAL_REAL_DATA_DIR=...). The folder may not exist.
std::filesystem::path real_data_dir();

// Reads a BROAD *_imu_dec4.csv file: a header naming the columns t_s, acc_x_mps2 ..
// acc_z_mps2, gyr_x_radps .. gyr_z_radps, mag_x_uT .. mag_z_uT, opt_qw, opt_qx, opt_qy,
// opt_qz, movement (any order, other columns ignored), then one comma-separated row per
// sample. Every value must be a finite number except the quaternion's, which are all
// four NaN ("nan") where optical tracking was lost. kAbsent when the file does not
// exist; kMalformed, naming the line and the column, for a missing column, a short row,
// a non-numeric or non-finite value, a partly NaN quaternion or one whose norm is not
// within 1e-3 of 1 (the file keeps six decimals, so a unit quaternion's norm is within
// 1e-5 of 1).
TrialLoad load_trial(const std::filesystem::path& csv, RealTrial* trial);

// load_trial(real_data_dir() / relative_path(which)); kAbsent names the path and says
// that the real data (../shared/data/real) is not there.
TrialLoad load_broad_trial(BroadTrial which, RealTrial* trial);

// A synthetic stand-in with exact truth, for tests that must not depend on the real
// data: the simulator's trajectory and world field with an undistorted, noise-free
// sensor (mag_uT = the body-frame field of strength field_uT), the orientation converted
// from the simulator's world frame (x north, y west, z up) to ENU, every sample with an
// attitude, accelerometer = the body-frame up vector times 9.81, gyroscope zero.
RealTrial synthetic_trial(Trajectory trajectory, std::int64_t samples, double field_uT,
                          double inclination_deg, std::uint64_t seed);

// A known distortion m_d = S m_true + b.
struct Distortion {
  Eigen::Matrix3d scale = Eigen::Matrix3d::Identity();  // S, symmetric positive definite
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();     // b, uT

  // S m + b for each column of m (uT).
  Eigen::Matrix3Xd apply(const Eigen::Ref<const Eigen::Matrix3Xd>& m_true_uT) const;
  // The calibration that undoes it: W = S^-1, offset b, field_strength as given (uT;
  // only directions matter to the heading metrics, so any positive value serves).
  Calibration truth(double field_strength_uT) const;
};

// The distorted trial as a log magcal_fit would read: the magnetometer after the
// distortion (uT), the accelerometer (m/s^2) and gyroscope (rad/s) columns with their
// units, the time, and line numbers 2, 3, ... (a header on line 1).
Samples distorted_samples(const RealTrial& trial, const Distortion& distortion);

// The samples whose optical attitude is within max_tilt_deg of level (the body's up
// within that angle of the world's), in time order: a vehicle's attitudes.
RealTrial level_part(const RealTrial& trial, double max_tilt_deg);

// Issue 12's draw: S = Q diag(s) Q^T with s uniform in [0.8, 1.25] and Q a rotation
// uniform over SO(3); b uniform in [-60, 60] uT per component. Deterministic for a seed
// on every platform (std::mt19937_64, no std:: distributions).
Distortion draw_distortion(std::uint64_t seed);

// The world field's azimuth, radians: atan2(east, north) of an ENU vector.
double heading_rad(const Eigen::Vector3d& enu);

// The heading error the calibration adds, degrees RMS (see the top of this file):
// distorted = the trial's mag_uT after a Distortion (3 x N), estimate = the calibration
// under test. Samples without an optical attitude are left out. Precondition:
// distorted.cols() == trial.size() and trial.attitude_count() > 0.
double heading_error_deg(const RealTrial& trial,
                         const Eigen::Ref<const Eigen::Matrix3Xd>& distorted,
                         const Calibration& estimate);

struct WorldSpread {
  double direction_deg = 0.0;  // RMS angle of R(q) h_i / |h_i| from their mean
  double heading_deg = 0.0;    // RMS of their headings about the mean heading
  std::int64_t samples = 0;    // samples used (attitude known, rate below the limit)
};

// World spread of calibration applied to raw (3 x N, same length as the trial), over
// the samples with an optical attitude and |gyro| <= max_rate_radps (slow samples:
// the optical and inertial clocks then matter least). samples = 0 and both figures NaN
// when none qualifies.
WorldSpread world_spread_deg(
    const RealTrial& trial, const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
    const Calibration& calibration,
    double max_rate_radps = std::numeric_limits<double>::infinity());

}  // namespace magcal::test_support

#endif  // MAGCAL_TESTS_SUPPORT_REAL_TRIAL_H_
