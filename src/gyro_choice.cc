// The gyroscope-aided choice (gyro_choice.h).
#include "gyro_choice.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <optional>
#include <string>
#include <utility>

#include "aided_start.h"
#include "ellipsoid.h"
#include "gyro_fit.h"
#include "heading_error.h"
#include "printf_string.h"
#include "uncertainty.h"

namespace magcal::internal {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kRadToDeg = 180.0 / kPi;

// RMS angle, degrees, between the field directions two calibrations give the points of
// the first one's ellipsoid over the sphere: (b, W) against calibration.
double shift_deg(const Calibration& calibration, const Eigen::Vector3d& offset,
                 const Eigen::Matrix3d& soft_iron) {
  static const Eigen::Matrix3Xd sphere = fibonacci_sphere(kSphereAverageDirections);
  const Ellipsoid ellipsoid = ellipsoid_of(calibration);
  double sum = 0.0;
  for (Eigen::Index k = 0; k < sphere.cols(); ++k) {
    const Eigen::Vector3d m = ellipsoid.centre + ellipsoid.shape * sphere.col(k);
    const Eigen::Vector3d a = calibration.soft_iron * (m - calibration.offset);
    const Eigen::Vector3d b = soft_iron * (m - offset);
    const double angle = std::atan2(a.cross(b).norm(), a.dot(b));
    sum += angle * angle;
  }
  return kRadToDeg * std::sqrt(sum / static_cast<double>(sphere.cols()));
}

GyroFitOptions gyro_fit_options(const FitOptions& options) {
  GyroFitOptions out;
  out.pairs.pair_seconds = options.gyroscope.pair_seconds;
  out.max_delay_s = options.gyroscope.max_delay_s;
  out.max_iterations = options.max_iterations;
  out.num_threads = options.num_threads;
  out.time_blocks = options.uncertainty.time_blocks;
  return out;
}

// The gyroscope-aided fit's own figures, degrees, from its sandwich covariance: the
// heading error over the whole sphere (the vertical unknown, at the summary's
// inclination) and the 3-D direction error over the sphere.
struct OwnFigures {
  double heading_deg = 0.0;
  double direction_deg = 0.0;
};

OwnFigures own_figures(const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
                       const GyroFitResult& fit, const Eigen::VectorXd& weights,
                       double inclination_deg) {
  Ellipsoid ellipsoid;
  ellipsoid.centre = fit.offset;
  const Eigen::Matrix3d shape = fit.soft_iron.inverse();
  ellipsoid.shape = 0.5 * (shape + shape.transpose());
  const Eigen::Matrix3Xd directions =
      aided_directions(raw, fit.offset, fit.soft_iron, weights);
  HeadingContext context;
  context.inclination_rad = inclination_deg * kPi / 180.0;
  const HeadingErrorForms forms = heading_error_forms(ellipsoid, directions, context);
  const Matrix9d theta = theta_covariance_of(fit.covariance, ellipsoid.shape);
  OwnFigures out;
  out.heading_deg = predict_heading_error(forms, theta).sphere_deg;
  out.direction_deg = figure_deg(forms.direction, theta);
  return out;
}

void describe(const GyroFitResult& fit, FitSummary::Gyroscope* g) {
  g->status = to_string(fit.status);
  g->pairs = fit.pairs;
  g->delay_ms = 1e3 * fit.delay_s;
  if (fit.covariance.rows() == 13)
    g->delay_sigma_ms = 1e3 * std::sqrt(fit.covariance(9, 9));
  g->bias_radps = fit.bias_radps;
  g->pair_residual_percent = 100.0 * fit.rotation_sigma;
}

// The gyroscope-aided calibration in the summary, with the figures of gyro_choice.h.
void adopt(const Eigen::Ref<const Eigen::Matrix3Xd>& raw, const GyroFitResult& fit,
           const OwnFigures& own, const FitOptions& options, FitSummary* summary) {
  set_aided_calibration(raw, fit.offset, fit.soft_iron, options, summary);
  for (double* figure : {&summary->predicted_heading_error_deg,
                         &summary->predicted_heading_error_visited_deg,
                         &summary->predicted_heading_error_sphere_deg}) {
    *figure = std::max(*figure, own.heading_deg);
  }
  summary->predicted_direction_error_deg =
      std::max(summary->predicted_direction_error_deg, own.direction_deg);
}

}  // namespace

FitSummary choose_with_gyro(const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
                            const Eigen::Ref<const Eigen::Matrix3Xd>& gyro,
                            const std::vector<double>& time_s, const FitOptions& options,
                            FitSummary summary) {
  FitSummary::Gyroscope& g = summary.gyroscope;
  g.attempted = true;
  if (summary.gravity.used) {
    g.reason = "not used: the accelerometer-aided fit is used";
    return summary;
  }
  if (!summary.ok()) {
    g.reason = "not used: the magnitude-only fit refused";
    return summary;
  }
  const std::optional<Ellipsoid> start = joint_start(raw, summary, options);
  if (!start || !(summary.predicted_direction_error_deg > 0.0)) {
    g.reason = "not used: the magnitude-only fit has no calibration with figures";
    return summary;
  }
  const Eigen::VectorXd weights = joint_weights(raw, *start, summary, options);
  const GyroFitResult fit =
      fit_with_gyro(raw, gyro, time_s, weights, *start, gyro_fit_options(options));
  describe(fit, &g);
  if (!fit.ok()) {
    g.reason = "not used: " + fit.message;
    return summary;
  }
  g.shift_deg = shift_deg(summary.calibration, fit.offset, fit.soft_iron);
  g.shift_limit_deg =
      options.gyroscope.max_shift_ratio * summary.predicted_direction_error_deg;
  if (!(g.shift_deg <= g.shift_limit_deg)) {
    g.reason = printf_string(
        "not used: it turns the field direction by %.2g deg RMS from the magnitude-only "
        "fit, more than %.3g x that fit's predicted %.2g deg: are the gyroscope's axes "
        "the magnetometer's, and its unit and the time column right?",
        g.shift_deg, options.gyroscope.max_shift_ratio,
        summary.predicted_direction_error_deg);
    return summary;
  }
  const OwnFigures own = own_figures(raw, fit, weights, summary.inclination_deg);
  const double predicted = std::max(summary.predicted_heading_error_deg, own.heading_deg);
  if (options.on_poor_quality == OnPoorQuality::kRefuse &&
      predicted > options.max_heading_error_deg) {
    g.reason = printf_string(
        "not used: its own uncertainty (%.2g deg) makes the predicted heading error %.3g "
        "deg, above the %.2g deg limit",
        own.heading_deg, predicted, options.max_heading_error_deg);
    return summary;
  }
  adopt(raw, fit, own, options, &summary);
  g.used = true;
  g.reason = printf_string(
      "used: %lld pairs, timing %.3g ms, field direction %.2g deg from the "
      "magnitude-only "
      "fit (at most %.2g)",
      static_cast<long long>(fit.pairs), g.delay_ms, g.shift_deg, g.shift_limit_deg);
  return summary;
}

}  // namespace magcal::internal
