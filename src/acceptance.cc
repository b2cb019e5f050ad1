#include "acceptance.h"

#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "printf_string.h"

namespace magcal::internal {
namespace {

FitSummary refused(FitSummary summary, FitStatus status, std::string message) {
  summary.status = status;
  summary.message = std::move(message);
  return summary;
}

// What to do about a poor fit: the coverage's hint (an axis to turn about), else, when
// the residual's structure rather than white noise makes most of the predicted error, the
// field's fault, else more orientations.
std::string refusal_hint(const FitSummary& summary) {
  if (!summary.coverage.hints.empty()) return summary.coverage.hints.front();
  const double total = summary.predicted_heading_error_deg;
  const double noise = summary.predicted_heading_error_noise_deg;
  if (std::isfinite(total) && total > 0.0 && noise < 0.5 * total &&
      (summary.time_correlated_structure || summary.repeatable_structure)) {
    return "the residual holds structure beyond the sensor's noise (the field changed "
           "during the log or over the volume it moved in): log again away from iron, "
           "magnets and moving machines, or accept more with --max-heading-error";
  }
  return "turn the sensor through more orientations";
}

// The nonlinearity guard's refusal (nonlinearity_guard.h): what the refits showed, and
// what to do. More data of the same motion do not help as surely as other orientations:
// the coverage's hint, or that.
std::string unstable(const FitSummary& summary, const FitOptions& options) {
  const double coverage_percent = 100.0 * summary.coverage.fraction;
  const std::string rotate = summary.coverage.hints.empty()
                                 ? "turn the sensor through more orientations"
                                 : summary.coverage.hints.front();
  if (!std::isfinite(summary.refit_difference_deg)) {
    return printf_string(
        "a refit on half of the data did not converge: the fit is unstable (coverage "
        "%.0f %%): %s",
        coverage_percent, rotate.c_str());
  }
  return printf_string(
      "refits on halves of the data differ by %.2g deg RMS in heading where the "
      "uncertainty predicts %.2g deg (%.2g of its standard deviations per parameter, "
      "more than %.2g): the fit is unstable (coverage %.0f %%): %s",
      summary.refit_difference_deg, summary.refit_predicted_deg, summary.refit_ratio,
      options.stability.max_refit_ratio, coverage_percent, rotate.c_str());
}

}  // namespace

bool check_calibration(FitSummary* summary) {
  std::string invalid;
  if (!summary->calibration.Validate(&invalid)) {
    *summary = refused(std::move(*summary), FitStatus::kNoConvergence,
                       "the fit produced an invalid calibration: " + invalid);
    return false;
  }
  if (!std::isfinite(summary->rms_after)) {
    *summary = refused(std::move(*summary), FitStatus::kNoConvergence,
                       "the calibrated magnitudes are not finite");
    return false;
  }
  return true;
}

FitSummary accept(FitSummary summary, const ModelFit& chosen, bool has_reference,
                  const FitOptions& options) {
  const double coverage_percent = 100.0 * summary.coverage.fraction;
  const std::string hint = refusal_hint(summary);
  if (!chosen.conditioned) {
    return refused(
        std::move(summary), FitStatus::kIllConditioned,
        printf_string("the data cannot pin down the %s model (reciprocal condition "
                      "%.2g, coverage %.0f %%): %s",
                      to_string(chosen.model), chosen.reciprocal_condition,
                      coverage_percent, hint.c_str()));
  }
  if (!has_reference) {
    return refused(
        std::move(summary), FitStatus::kIllConditioned,
        printf_string("the %s model cannot be checked against a larger one (the data "
                      "cannot pin one down, coverage %.0f %%): %s",
                      to_string(chosen.model), coverage_percent, hint.c_str()));
  }
  if (!summary.covariance.allFinite() ||
      !std::isfinite(summary.predicted_heading_error_deg) ||
      !std::isfinite(summary.noise_sigma)) {
    summary.covariance.setZero();
    return refused(std::move(summary), FitStatus::kNoConvergence,
                   "the uncertainty of the fit is not finite");
  }
  // The quality verdicts, in order: refused with the first (kRefuse), or all kept as
  // warnings of a kOk summary (kWarn).
  std::vector<std::pair<FitStatus, std::string>> poor;
  if (summary.stability_checked &&
      !(summary.refit_ratio <= options.stability.max_refit_ratio)) {
    // The nonlinearity guard first: when the fit is unstable, every figure below is first
    // order in an error that is not small.
    poor.emplace_back(FitStatus::kIllConditioned, unstable(summary, options));
  }
  if (summary.coverage.fraction < options.min_coverage) {
    poor.emplace_back(
        FitStatus::kIllConditioned,
        printf_string(
            "coverage %.0f %% is below the %.0f %% needed: the calibration would "
            "be extrapolated to directions never seen (predicted heading error "
            "%.2g deg holds only if the model is exact there): %s",
            coverage_percent, 100.0 * options.min_coverage,
            summary.predicted_heading_error_deg, hint.c_str()));
  }
  if (summary.coverage.single_axis) {
    // One circle of field directions: the offset and shape along its axis are pinned
    // down only by the wobble about the circle, and the fit's figures are first order in
    // what it barely sees (a real one-axis log differs from the same sensor's full-sphere
    // fit by 5 deg where it predicted 0.1).
    poor.emplace_back(
        FitStatus::kIllConditioned,
        printf_string("the field directions lie on one circle (coverage %.0f %%): the "
                      "calibration is pinned down in its plane only: %s",
                      coverage_percent, hint.c_str()));
  }
  const char* envelope = to_string(summary.heading_envelope);
  if (summary.predicted_heading_error_deg > options.max_heading_error_deg) {
    const bool model_error_dominates =
        summary.model_error_deg > chosen.predicted_direction_error_deg;
    poor.emplace_back(
        FitStatus::kHeadingErrorTooLarge,
        model_error_dominates
            ? printf_string(
                  "predicted heading error %.2g deg RMS exceeds the %.2g deg limit: the "
                  "%s model cannot represent this distortion (model error %.2g deg "
                  "against a larger model); fit the symmetric model",
                  summary.predicted_heading_error_deg, options.max_heading_error_deg,
                  to_string(summary.model), summary.model_error_deg)
            : printf_string(
                  "predicted heading error %.2g deg RMS over %s exceeds the %.2g deg "
                  "limit (coverage %.0f %%): %s%s",
                  summary.predicted_heading_error_deg, envelope,
                  options.max_heading_error_deg, coverage_percent, hint.c_str(),
                  summary.level_sweep_possible
                      ? "; if this log is a vehicle's (turns about one axis at small "
                        "tilts) and the device is used that way, give --attitudes level "
                        "(FitOptions::attitudes)"
                      : ""));
  }
  // Beyond the attitudes of use the calibration is extrapolated: a warning, never a
  // refusal, with the rotation hint.
  std::vector<std::string> warnings = std::move(summary.warnings);
  if (summary.heading_envelope != FitSummary::HeadingEnvelope::kSphere &&
      summary.predicted_heading_error_sphere_deg > options.max_heading_error_deg) {
    warnings.push_back(printf_string(
        "over the whole sphere the predicted heading error is %.2g deg RMS (the "
        "calibration is extrapolated beyond %s): %s",
        summary.predicted_heading_error_sphere_deg, envelope, hint.c_str()));
  }
  summary.warnings = std::move(warnings);
  if (!poor.empty() && options.on_poor_quality == OnPoorQuality::kRefuse) {
    return refused(std::move(summary), poor.front().first,
                   std::move(poor.front().second));
  }
  summary.status = FitStatus::kOk;
  summary.message = printf_string(
      "fitted %s model to %lld samples: predicted heading error %.2g deg RMS over %s, "
      "coverage %.0f %%",
      to_string(summary.model), static_cast<long long>(summary.samples_used),
      summary.predicted_heading_error_deg, envelope, coverage_percent);
  for (auto& verdict : poor) summary.warnings.push_back(std::move(verdict.second));
  for (const std::string& warning : summary.warnings) {
    summary.message += "; warning: " + warning;
  }
  return summary;
}

}  // namespace magcal::internal
