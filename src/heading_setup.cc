#include "heading_setup.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include "printf_string.h"
#include "robust_statistics.h"

namespace magcal::internal {

double gyro_to_radps(const std::string& units) {
  if (units == "rad/s") return 1.0;
  if (units == "deg/s") return 3.14159265358979323846 / 180.0;
  return 0.0;
}

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDegreesPerRadian = 180.0 / kPi;

// The calibrated direction of a raw sample under an ellipsoid: M^-1 (m - c), unit.
Eigen::Vector3d calibrated_direction(const Eigen::Matrix3d& shape_inverse,
                                     const Eigen::Vector3d& centre,
                                     const Eigen::Vector3d& raw) {
  return (shape_inverse * (raw - centre)).normalized();
}

// The axis a sweep turned about, when the calibrated directions form a band around one
// (a vehicle turning, tilted a little): every 30-degree sector of azimuth about the axis
// is visited, and no direction comes within kSweepHoleDeg of the axis on the band's side
// (a cap or a hemisphere has directions there). A sweep whose field comes close to its
// axis (inclination 60 deg with +-20 deg of pitch and roll: within 2 deg) is not told
// from a cap this way; an accelerometer tells its verticals, or the user
// (AttitudesOfUse::kLevel, which skips the hole test). The axis is the direction the
// directions spread least along about their mean, signed towards the band. And a band
// is flat: along that axis the directions spread at most kBandMaxFlatness times as much
// as along the next one. A full sphere spreads about equally along every axis (0.76-0.98
// measured from 40 to 800 samples; a sparse one can leave a 15-degree hole and visit
// every sector); sweeps within +-10 to +-30 deg of level at inclinations 0-70 deg give
// 0.10-0.58 (+-20 deg at 60 deg: 0.47-0.51), the figure-eight 0.61.
constexpr double kSweepHoleDeg = 15.0;
constexpr int kSweepSectors = 12;
constexpr double kBandMaxFlatness = 0.7;
// Below this many samples AttitudesOfUse::kAuto does not take a band for a sweep: the
// start's directions of a sparse full sphere can pass both tests by chance (over 100
// draws of a full tumble with 2-5 % noise: 9-17 of them at 30-60 samples, 3-4 at 80,
// none at 100, 150 or 300). A single circle (the coverage's) is taken at any count.
constexpr Eigen::Index kMinAutoSweepSamples = 100;

// What one pass over the start's directions says about a band around their axis.
struct Band {
  // The axis, when every sector of azimuth about it is visited (or the coverage found
  // one circle).
  std::optional<Eigen::Vector3d> axis;
  bool hole_empty = false;  // no direction within kSweepHoleDeg of the axis
};

Band find_band(const Eigen::Ref<const Eigen::Matrix3Xd>& raw, const Ellipsoid& start,
               const Coverage& start_coverage) {
  Band band;
  if (start_coverage.single_axis) {
    band.axis = start_coverage.rotation_axis.normalized();
    band.hole_empty = true;
    return band;
  }
  if (raw.cols() < kSweepSectors) return band;
  const Eigen::Matrix3d shape_inverse = start.shape.inverse();
  Eigen::Matrix3Xd directions(3, raw.cols());
  for (Eigen::Index i = 0; i < raw.cols(); ++i) {
    directions.col(i) = calibrated_direction(shape_inverse, start.centre, raw.col(i));
  }
  const Eigen::Vector3d mean = directions.rowwise().mean();
  // Centred: about their mean the directions of a band spread least along its axis.
  const Eigen::Matrix3Xd centred = directions.colwise() - mean;
  const Eigen::Matrix3d scatter = centred * centred.transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(scatter);
  if (!(eigen.eigenvalues()(0) <= kBandMaxFlatness * eigen.eigenvalues()(1))) return band;
  Eigen::Vector3d axis = eigen.eigenvectors().col(0);
  if (axis.dot(mean) < 0.0) axis = -axis;
  const Eigen::Vector3d a = eigen.eigenvectors().col(1), b = eigen.eigenvectors().col(2);
  const double hole = std::cos(kSweepHoleDeg / kDegreesPerRadian);
  std::array<bool, kSweepSectors> visited{};
  band.hole_empty = true;
  for (Eigen::Index i = 0; i < directions.cols(); ++i) {
    const Eigen::Vector3d u = directions.col(i);
    if (!u.allFinite()) continue;
    const double along = u.dot(axis);
    if (along > hole) band.hole_empty = false;  // at the axis: a cap, not a band
    const double azimuth = std::atan2(u.dot(b), u.dot(a)) + kPi;
    const int sector = std::min(kSweepSectors - 1,
                                static_cast<int>(azimuth / (2.0 * kPi) * kSweepSectors));
    visited[static_cast<std::size_t>(sector)] = true;
  }
  for (bool v : visited) {
    if (!v) return band;
  }
  band.axis = axis;
  return band;
}

}  // namespace

HeadingSetup::HeadingSetup(const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
                           const Ellipsoid& start, const Coverage& start_coverage,
                           const InertialSamples& inertial, const FitOptions& options) {
  const AttitudesOfUse attitudes = options.attitudes;
  if (attitudes != AttitudesOfUse::kAny && inertial.accel != nullptr &&
      inertial.accel->cols() == raw.cols()) {
    use_accelerometer(raw, start, inertial, options);
  }
  const Band band = verticals_.cols() == 0 && attitudes != AttitudesOfUse::kAny
                        ? find_band(raw, start, start_coverage)
                        : Band();
  // kAuto takes a band only with its hole empty, from enough samples to tell it from a
  // sparse sphere; kLevel (the user's word) any band.
  const bool sweep = band.hole_empty &&
                     (start_coverage.single_axis || raw.cols() >= kMinAutoSweepSamples);
  const std::optional<Eigen::Vector3d> axis =
      sweep || attitudes == AttitudesOfUse::kLevel ? band.axis : std::nullopt;
  level_sweep_possible_ = attitudes == AttitudesOfUse::kAuto && band.axis && !sweep;
  if (attitudes == AttitudesOfUse::kLevel && verticals_.cols() == 0 && !axis &&
      warning_.empty()) {
    warning_ =
        "--attitudes level: the log did not turn all round one axis, so the heading "
        "figures are over every attitude";
  }
  if (axis) {
    // A sweep about one axis: its axis is the vertical, and the directions' component
    // along it is the sine of the inclination.
    sweep_axis_ = *axis;
    const Eigen::Matrix3d shape_inverse = start.shape.inverse();
    double sum = 0.0;
    for (Eigen::Index i = 0; i < raw.cols(); ++i) {
      sum +=
          calibrated_direction(shape_inverse, start.centre, raw.col(i)).dot(*sweep_axis_);
    }
    const double mean =
        std::clamp(std::abs(sum) / static_cast<double>(raw.cols()), 0.0, 1.0);
    inclination_deg_ = std::asin(mean) * kDegreesPerRadian;
    source_ = FitSummary::InclinationSource::kSweep;
  }
  if (options.inclination_deg.has_value()) {
    inclination_deg_ = *options.inclination_deg;
    source_ = FitSummary::InclinationSource::kGiven;
  }
}

void HeadingSetup::use_accelerometer(const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
                                     const Ellipsoid& start,
                                     const InertialSamples& inertial,
                                     const FitOptions& options) {
  const Eigen::Matrix3Xd& accel = *inertial.accel;
  const Eigen::Index n = raw.cols();
  std::vector<double> magnitudes;
  magnitudes.reserve(static_cast<std::size_t>(n));
  for (Eigen::Index i = 0; i < n; ++i) {
    const double a = accel.col(i).norm();
    if (std::isfinite(a) && a > 0.0) magnitudes.push_back(a);
  }
  if (magnitudes.size() < static_cast<std::size_t>(kMinStaticSamples)) return;
  const double gravity = median_in_place(&magnitudes);
  const bool rate_known = inertial.gyro != nullptr && inertial.gyro->cols() == n &&
                          inertial.gyro_to_radps > 0.0;
  const AccelerometerOptions& limits = options.accelerometer;
  const Eigen::Matrix3d shape_inverse = start.shape.inverse();
  Eigen::Matrix3Xd verticals = Eigen::Matrix3Xd::Zero(3, n);
  std::vector<double> dips;
  for (Eigen::Index i = 0; i < n; ++i) {
    const double a = accel.col(i).norm();
    if (!(std::abs(a - gravity) <= limits.static_tolerance * gravity)) continue;
    if (rate_known) {
      const double rate = inertial.gyro->col(i).norm() * inertial.gyro_to_radps;
      if (!(rate <= limits.static_rate_radps)) continue;
    }
    const Eigen::Vector3d up = accel.col(i) / a;
    const Eigen::Vector3d h =
        calibrated_direction(shape_inverse, start.centre, raw.col(i));
    if (!h.allFinite()) continue;
    verticals.col(i) = up;
    dips.push_back(std::asin(std::clamp(-up.dot(h), -1.0, 1.0)));
  }
  if (static_cast<std::int64_t>(dips.size()) < kMinStaticSamples) return;
  std::vector<double> sorted = dips;
  const double dip = median_in_place(&sorted);
  Eigen::VectorXd deviations(static_cast<Eigen::Index>(dips.size()));
  for (std::size_t k = 0; k < dips.size(); ++k) deviations(k) = dips[k] - dip;
  const double spread_deg = robust_sigma(deviations) * kDegreesPerRadian;
  if (spread_deg > kMaxInclinationSpreadDeg) {
    warning_ = printf_string(
        "the accelerometer was not used for the heading figures: the angle between it "
        "and the field varies by %.0f deg across its %zu static samples, so its axes "
        "are not the magnetometer's (on an MPU-9250 the AK8963's x and y are swapped "
        "and z reversed)",
        spread_deg, dips.size());
    return;
  }
  verticals_ = std::move(verticals);
  static_samples_ = static_cast<std::int64_t>(dips.size());
  inclination_deg_ = dip * kDegreesPerRadian;
  source_ = FitSummary::InclinationSource::kAccelerometer;
}

HeadingContext HeadingSetup::context() const {
  HeadingContext context;
  context.verticals = verticals_.cols() > 0 ? &verticals_ : nullptr;
  context.sweep_axis = sweep_axis_;
  context.inclination_rad = inclination_deg_ / kDegreesPerRadian;
  return context;
}

FitSummary::HeadingEnvelope HeadingSetup::envelope() const {
  if (verticals_.cols() > 0) return FitSummary::HeadingEnvelope::kVertical;
  if (sweep_axis_) return FitSummary::HeadingEnvelope::kSweepAxis;
  return FitSummary::HeadingEnvelope::kSphere;
}

}  // namespace magcal::internal
