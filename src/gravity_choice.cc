// The accelerometer-aided model choice (gravity_choice.h).
#include "gravity_choice.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "acceptance.h"
#include "aided_start.h"
#include "ellipsoid.h"
#include "gravity_fit.h"
#include "heading_error.h"
#include "model_selection.h"
#include "printf_string.h"
#include "uncertainty.h"

namespace magcal::internal {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDegToRad = kPi / 180.0;
constexpr double kStandardGravity = 9.80665;

double median(std::vector<double> values) {
  if (values.empty()) return std::numeric_limits<double>::quiet_NaN();
  const auto middle = values.begin() + static_cast<std::ptrdiff_t>(values.size() / 2);
  std::nth_element(values.begin(), middle, values.end());
  return *middle;
}

// sqrt(max(0, a^2 - b^2)): what a figure adds to its white-noise part.
double excess(double total, double noise) {
  if (!std::isfinite(total) || !std::isfinite(noise)) return 0.0;
  return std::sqrt(std::max(0.0, total * total - noise * noise));
}

// The joint fit's figures in FitSummary::gravity.
void describe_joint(const GravityFitResult& joint, const FitSummary& magnitude_only,
                    FitSummary::Gravity* gravity) {
  gravity->status = to_string(joint.status);
  gravity->dip_deg = joint.dip_rad / kDegToRad;
  gravity->dip_given = joint.dip_fixed;
  gravity->misalignment_deg = Eigen::AngleAxisd(joint.alignment).angle() / kDegToRad;
  if (joint.structured_covariance.rows() == 13) {
    gravity->misalignment_sigma_deg =
        std::sqrt(joint.structured_covariance.block<3, 3>(9, 9).trace()) / kDegToRad;
  }
  gravity->dip_chi2 = joint.dip_chi2;
  gravity->dip_chi2_limit = joint.dip_chi2_limit;
  gravity->static_samples = joint.static_samples;
  if (!joint.ok()) return;
  // The magnitude-only fit's structured part: what its residual holds beyond noise (a
  // field varying over the volume, a disturbance) biases the joint fit as well.
  const double structured = excess(magnitude_only.predicted_heading_error_deg,
                                   magnitude_only.predicted_heading_error_noise_deg);
  gravity->predicted_heading_error_deg =
      std::hypot(joint.predicted_heading_error_structured_deg, structured);
  gravity->predicted_heading_error_noise_deg = joint.predicted_heading_error_deg;
}

// The summary of the joint fit before the verdict: its calibration (alignment and dip
// included), covariance, predicted figures, coverage and solver.
FitSummary joint_summary(const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
                         const GravityFitResult& joint, const Eigen::VectorXd& weights,
                         FitSummary summary, const FitOptions& options) {
  const Eigen::Matrix3d shape = joint.soft_iron.inverse();  // unit field
  const bool field_given = options.field_strength.has_value();
  // The rotation leaves |h|, so rms_after, as it is.
  set_aided_calibration(raw, joint.offset, joint.soft_iron, options, &summary);
  Calibration& c = summary.calibration;
  c.alignment = joint.alignment;
  c.dip = Dip{joint.dip_rad / kDegToRad,
              joint.dip_fixed ? DipSource::kGiven : DipSource::kEstimated};

  const Matrix9d theta = theta_covariance_of(joint.structured_covariance, shape);
  summary.covariance =
      calibration_covariance(shape, theta, field_given, c.field_strength);
  summary.model = Model::kSymmetric;
  summary.model_reason = "accelerometer-aided: joint fit of the magnitude and the dip";
  summary.model_error_deg = 0.0;
  summary.warnings.clear();
  summary.iterations = joint.iterations;
  summary.termination = "CONVERGENCE";
  summary.solver_report = joint.report;
  if (!(summary.noise_sigma > 0.0)) summary.noise_sigma = joint.mag_noise_sigma;
  if (!(summary.white_noise_sigma > 0.0))
    summary.white_noise_sigma = joint.mag_noise_sigma;
  summary.time_correlated_structure =
      summary.time_correlated_structure || joint.time_structure_z > 1.0;

  // Calibrated directions (outliers left out) for the coverage and the visited figures.
  const Eigen::Matrix3Xd directions =
      aided_directions(raw, joint.offset, joint.soft_iron, weights);
  summary.coverage = compute_coverage(directions, options.coverage);

  // Over the static samples' attitudes: the joint fit's own figure. Over the visited
  // directions and the sphere (vertical unknown): heading_error.h from (b, W), plus the
  // rotation's share tr(Cov r) / (3 cos^2 dip) (its direction error averaged over the
  // sphere and the unknown vertical), plus the magnitude-only structured part.
  const FitSummary::Gravity& gravity = summary.gravity;
  summary.predicted_heading_error_deg = gravity.predicted_heading_error_deg;
  summary.predicted_heading_error_noise_deg = gravity.predicted_heading_error_noise_deg;
  HeadingErrorInputs inputs;
  inputs.ellipsoid.centre = joint.offset;
  inputs.ellipsoid.shape = shape;
  inputs.covariance = theta;
  inputs.directions = &directions;
  inputs.context.inclination_rad = joint.dip_rad;
  const HeadingErrorPrediction spread = predict_heading_error(inputs);
  const double cos_dip = std::max(0.05, std::cos(joint.dip_rad));
  const double rotation_deg =
      std::sqrt(joint.structured_covariance.block<3, 3>(9, 9).trace() / 3.0) /
      (cos_dip * kDegToRad);
  const double structured = excess(gravity.predicted_heading_error_deg,
                                   joint.predicted_heading_error_structured_deg);
  auto total = [&](double figure) {
    return std::sqrt(figure * figure + rotation_deg * rotation_deg +
                     structured * structured);
  };
  summary.predicted_heading_error_visited_deg = total(spread.visited_deg);
  summary.predicted_heading_error_sphere_deg = total(spread.sphere_deg);
  summary.predicted_direction_error_deg =
      std::sqrt(2.0) * cos_dip * summary.predicted_heading_error_sphere_deg;
  summary.predicted_direction_error_noise_deg = summary.predicted_direction_error_deg;
  summary.heading_envelope = FitSummary::HeadingEnvelope::kVertical;
  summary.inclination_deg = joint.dip_rad / kDegToRad;
  summary.inclination_source = joint.dip_fixed
                                   ? FitSummary::InclinationSource::kGiven
                                   : FitSummary::InclinationSource::kAccelerometer;
  summary.static_samples = joint.static_samples;
  return summary;
}

// The verdict of acceptance.h on the joint fit's summary (a conditioned symmetric fit:
// its covariance exists, kOk said so). The one-circle rule is the magnitude-only fit's:
// there the offset and shape off the circle's plane are pinned by the wobble alone,
// while the joint fit's dip residual pins them and its covariance says how well (a
// level log turned about the vertical, used level).
FitSummary judge_joint(FitSummary summary, const FitOptions& options) {
  if (!check_calibration(&summary)) return summary;
  ModelFit chosen;
  chosen.model = Model::kSymmetric;
  chosen.conditioned = true;
  chosen.reciprocal_condition = 1.0;
  chosen.predicted_direction_error_deg = summary.predicted_direction_error_deg;
  const bool single_axis = summary.coverage.single_axis;
  summary.coverage.single_axis = false;
  FitSummary judged = accept(std::move(summary), chosen, true, options);
  judged.coverage.single_axis = single_axis;
  return judged;
}

// A magnitude-only calibration kept because the joint fit's dip is inconsistent still
// leaves the misalignment between the magnetometer and the accelerometer that the joint
// fit measured: when it is beyond kSignificantMisalignmentSigmas of its sigma (inflated
// by sqrt(dip chi2) for the inconsistency), its angle joins the predicted figures in
// quadrature (a rotation by it turns the heading by up to that angle), and the heading
// limit is applied again: refused (kRefuse) or a warning (kWarn). Simulated: a level
// vehicle in a 1 % gradient with a 2 deg misalignment measured 1.92 deg against a
// magnitude-only prediction of 0.77; the joint fit (inconsistent, chi2 1.30) saw 1.84
// deg (sigma 0.32), and the prediction became 1.99.
void count_unseen_misalignment(const GravityFitResult& joint, const FitOptions& options,
                               FitSummary* summary) {
  const FitSummary::Gravity& g = summary->gravity;
  const double sigma = g.misalignment_sigma_deg * std::sqrt(std::max(1.0, g.dip_chi2));
  if (!(g.misalignment_deg > kSignificantMisalignmentSigmas * sigma)) return;
  for (double* figure : {&summary->predicted_heading_error_deg,
                         &summary->predicted_heading_error_visited_deg,
                         &summary->predicted_heading_error_sphere_deg}) {
    *figure = std::hypot(*figure, g.misalignment_deg);
  }
  const std::string why = printf_string(
      "the magnetometer is turned by %.2g deg (sigma %.2g) against the accelerometer, "
      "which the magnitude-only calibration cannot correct (the joint fit that would is "
      "inconsistent: %s): predicted heading error %.2g deg RMS with it",
      g.misalignment_deg, sigma, joint.message.c_str(),
      summary->predicted_heading_error_deg);
  if (summary->predicted_heading_error_deg <= options.max_heading_error_deg) {
    summary->gravity.reason += "; " + why;
    return;
  }
  if (options.on_poor_quality == OnPoorQuality::kRefuse) {
    summary->status = FitStatus::kHeadingErrorTooLarge;
    summary->message =
        why + printf_string(", above the %.2g deg limit", options.max_heading_error_deg);
    return;
  }
  summary->warnings.push_back(why);
  summary->message += "; warning: " + why;
}

GravityFitOptions joint_options(const FitOptions& options) {
  GravityFitOptions joint;
  if (options.inclination_deg) joint.known_inclination_deg = *options.inclination_deg;
  joint.max_iterations = options.max_iterations;
  joint.num_threads = options.num_threads;
  joint.time_blocks = options.uncertainty.time_blocks;
  joint.structure_significance = options.uncertainty.significance;
  return joint;
}

}  // namespace

Eigen::Matrix3Xd accel_in_mps2(const Eigen::Matrix3Xd& accel, const std::string& units) {
  if (units == "m/s^2") return accel;
  if (units == "g") return kStandardGravity * accel;
  if (units == "mg") return 1e-3 * kStandardGravity * accel;
  std::vector<double> norms;
  for (Eigen::Index i = 0; i < accel.cols(); ++i) {
    if (accel.col(i).allFinite()) norms.push_back(accel.col(i).norm());
  }
  const double typical = median(std::move(norms));
  if (!(typical > 0.0)) return accel;
  return (kStandardGravity / typical) * accel;
}

FitSummary choose_with_gravity(const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
                               const InertialSamples& inertial,
                               const std::string& accel_units, const FitOptions& options,
                               FitSummary magnitude_only) {
  if (magnitude_only.status == FitStatus::kInvalidOptions ||
      magnitude_only.status == FitStatus::kTooFewSamples ||
      magnitude_only.offending_sample >= 0 || !raw.allFinite()) {
    return magnitude_only;
  }
  FitSummary::Gravity& gravity = magnitude_only.gravity;
  gravity.attempted = true;
  const std::optional<Ellipsoid> start = joint_start(raw, magnitude_only, options);
  if (!start) {
    gravity.reason = "not used: no ellipsoid to start the joint fit from";
    return magnitude_only;
  }
  const Eigen::VectorXd weights = joint_weights(raw, *start, magnitude_only, options);
  const Eigen::Matrix3Xd accel = accel_in_mps2(*inertial.accel, accel_units);
  const Eigen::Matrix3Xd gyro =
      inertial.gyro != nullptr && inertial.gyro_to_radps > 0.0
          ? Eigen::Matrix3Xd(inertial.gyro_to_radps * *inertial.gyro)
          : Eigen::Matrix3Xd(3, 0);
  const GravityFitResult joint =
      fit_with_gravity(raw, accel, gyro, weights, *start, joint_options(options));
  describe_joint(joint, magnitude_only, &gravity);
  if (!joint.ok()) {
    gravity.reason = "not used: " + joint.message;
    if (!magnitude_only.ok()) {
      magnitude_only.message += "; the accelerometer-aided fit: " + joint.message;
    }
    if (magnitude_only.ok() && joint.status == GravityFitStatus::kInconsistent) {
      count_unseen_misalignment(joint, options, &magnitude_only);
    }
    return magnitude_only;
  }
  const bool significant = gravity.misalignment_deg > kSignificantMisalignmentSigmas *
                                                          gravity.misalignment_sigma_deg;
  if (magnitude_only.ok() && !significant &&
      gravity.predicted_heading_error_deg > magnitude_only.predicted_heading_error_deg) {
    gravity.reason = printf_string(
        "not used: it predicts %.3g deg against the magnitude-only fit's %.3g deg, and "
        "its misalignment (%.2g deg, sigma %.2g) is not significant",
        gravity.predicted_heading_error_deg, magnitude_only.predicted_heading_error_deg,
        gravity.misalignment_deg, gravity.misalignment_sigma_deg);
    return magnitude_only;
  }
  const std::string why =
      !magnitude_only.ok()
          ? "used: the magnitude-only fit refused (" + magnitude_only.message + ")"
      : significant
          ? printf_string("used: its misalignment %.2g deg is significant (sigma %.2g)",
                          gravity.misalignment_deg, gravity.misalignment_sigma_deg)
          : printf_string(
                "used: it predicts %.3g deg against the magnitude-only fit's "
                "%.3g deg",
                gravity.predicted_heading_error_deg,
                magnitude_only.predicted_heading_error_deg);
  FitSummary chosen =
      judge_joint(joint_summary(raw, joint, weights, magnitude_only, options), options);
  if (magnitude_only.ok() && !chosen.ok()) {
    gravity.reason = "not used: the verdict refused it (" + chosen.message + ")";
    return magnitude_only;
  }
  chosen.gravity.used = true;
  chosen.gravity.reason = why;
  return chosen;
}

}  // namespace magcal::internal
