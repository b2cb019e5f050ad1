// What the heading figures need to know about a log besides the fit (heading_error.h):
// each sample's vertical, a single-axis sweep's axis, and the inclination, with where
// each came from (FitSummary::heading_envelope, inclination_source).
//
// Verticals come from the accelerometer's static samples: |a| within
// AccelerometerOptions::static_tolerance of the log's median |a| and, with a gyroscope,
// a rate below static_rate_radps. At rest an accelerometer reads +g along the body's up
// direction, so up = a / |a|, and the inclination is the median over them of
// asin(-up . h) with h the calibrated field direction. The accelerometer must share the
// magnetometer's axes: when the angle between them varies across the static samples by
// more than kMaxInclinationSpreadDeg, the frames differ (an MPU-9250's AK8963 is rotated
// against its accelerometer) and the verticals are not used, with a warning.
#ifndef MAGCAL_SRC_HEADING_SETUP_H_
#define MAGCAL_SRC_HEADING_SETUP_H_

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>

#include "ellipsoid.h"
#include "heading_error.h"
#include "magcal/coverage.h"
#include "magcal/fit.h"

namespace magcal::internal {

// The accelerometer and gyroscope readings of the samples, when the log has them.
struct InertialSamples {
  const Eigen::Matrix3Xd* accel = nullptr;  // 3 x N, any unit; NaN where missing
  const Eigen::Matrix3Xd* gyro = nullptr;   // 3 x N or null
  // Multiplies the gyro readings into rad/s (1 for rad/s, pi / 180 for deg/s); 0 when
  // their unit is unknown (then the rate test is skipped).
  double gyro_to_radps = 0.0;
};

// InertialSamples::gyro_to_radps for a unit as Samples::gyro_units names it: 1 for
// "rad/s", pi / 180 for "deg/s", 0 for any other (counts, unknown).
double gyro_to_radps(const std::string& units);

// The RMS spread of the per-sample inclination across the static samples above which
// the accelerometer is taken to be in another frame than the magnetometer. 5 degrees:
// a field that varies over a lab moves the dip by under 2 degrees (BROAD: 1.7); frames
// that differ by an axis swap move it by tens of degrees.
inline constexpr double kMaxInclinationSpreadDeg = 5.0;
// Fewest static samples whose verticals are used: fewer cannot support an inclination.
inline constexpr std::int64_t kMinStaticSamples = 10;

class HeadingSetup {
 public:
  // From the start's ellipsoid (its calibrated directions and their coverage) and the
  // inertial readings, if any. Preconditions: start valid; the inertial matrices, when
  // given, have raw.cols() columns.
  HeadingSetup(const Eigen::Ref<const Eigen::Matrix3Xd>& raw, const Ellipsoid& start,
               const Coverage& start_coverage, const InertialSamples& inertial,
               const FitOptions& options);
  HeadingSetup(const HeadingSetup&) = delete;
  HeadingSetup& operator=(const HeadingSetup&) = delete;

  // The context for predict_heading_error(); it refers to this object's verticals.
  HeadingContext context() const;

  FitSummary::HeadingEnvelope envelope() const;
  double inclination_deg() const { return inclination_deg_; }
  FitSummary::InclinationSource inclination_source() const { return source_; }
  std::int64_t static_samples() const { return static_samples_; }
  // A sentence for FitSummary::warnings (the accelerometer's frame), or empty.
  const std::string& warning() const { return warning_; }
  // FitSummary::level_sweep_possible.
  bool level_sweep_possible() const { return level_sweep_possible_; }

 private:
  void use_accelerometer(const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
                         const Ellipsoid& start, const InertialSamples& inertial,
                         const FitOptions& options);

  Eigen::Matrix3Xd verticals_;  // 3 x N, or empty when not used
  std::optional<Eigen::Vector3d> sweep_axis_;
  double inclination_deg_ = kDefaultInclinationDeg;
  FitSummary::InclinationSource source_ = FitSummary::InclinationSource::kAssumed;
  std::int64_t static_samples_ = 0;
  std::string warning_;
  bool level_sweep_possible_ = false;
};

}  // namespace magcal::internal

#endif  // MAGCAL_SRC_HEADING_SETUP_H_
