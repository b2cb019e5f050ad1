// FitSummary::BriefReport(): the summary in a few lines for a terminal.
#include <sstream>
#include <string>

#include "magcal/fit.h"
#include "printf_string.h"

namespace magcal {

std::string FitSummary::BriefReport() const {
  std::ostringstream out;
  out << "status: " << to_string(status);
  if (!message.empty()) out << " (" << message << ")";
  out << "\n";
  out << "model: " << to_string(model);
  if (!model_reason.empty()) out << " (" << model_reason << ")";
  out << "\nsamples used: " << samples_used << "\n";
  out << internal::printf_string("RMS |m| spread before: %.6g (%.3g %%)\n", rms_before,
                                 rms_before_percent);
  out << internal::printf_string("RMS |h| - field after:  %.6g (%.3g %%)\n", rms_after,
                                 rms_after_percent);
  out << internal::printf_string("noise sigma: %.4g, loss scale: %.4g, outliers: %zu\n",
                                 noise_sigma, loss_scale, outlier_indices.size());
  if (!saturated_indices.empty()) {
    out << "saturated: " << saturated_indices.size() << " left out (" << saturation
        << ")\n";
  }
  out << internal::printf_string("predicted heading error: %.3g deg RMS over %s",
                                 predicted_heading_error_deg,
                                 to_string(heading_envelope));
  if (model_error_deg > 0.0) {
    out << internal::printf_string(" (of which model error %.3g deg)", model_error_deg);
  }
  out << "\n";
  out << internal::printf_string(
      "  visited directions %.3g deg, whole sphere %.3g deg, white noise alone %.3g deg; "
      "inclination %.3g deg (%s)\n",
      predicted_heading_error_visited_deg, predicted_heading_error_sphere_deg,
      predicted_heading_error_noise_deg, inclination_deg, to_string(inclination_source));
  out << internal::printf_string(
      "weighting: %s (%.0f effective samples); residual: white sigma %.4g, structured "
      "%.4g%s%s\n",
      to_string(weighting), effective_samples, white_noise_sigma, structured_residual,
      time_correlated_structure ? ", correlated in time" : "",
      repeatable_structure ? ", repeatable over directions" : "");
  if (stability_checked) {
    out << internal::printf_string(
        "stability: refits on halves differ by %.3g deg, %.3g deg predicted (ratio "
        "%.3g)\n",
        refit_difference_deg, refit_predicted_deg, refit_ratio);
  }
  out << internal::printf_string("coverage: %.0f %% of %d cells",
                                 100.0 * coverage.fraction, coverage.cells);
  if (!coverage.hints.empty()) out << " (" << coverage.hints.front() << ")";
  out << "\n";
  if (!termination.empty()) {
    out << "solver: " << iterations << " iterations, " << termination << "\n";
  }
  if (gravity.attempted) {
    out << internal::printf_string(
        "accelerometer-aided fit: %s, %lld static samples, dip %.3g deg%s, misalignment "
        "%.3g deg (sigma %.2g), dip chi2 %.3g (limit %.3g), predicted heading error %.3g "
        "deg (noise %.3g): %s\n",
        gravity.status.c_str(), static_cast<long long>(gravity.static_samples),
        gravity.dip_deg, gravity.dip_given ? " (given)" : "", gravity.misalignment_deg,
        gravity.misalignment_sigma_deg, gravity.dip_chi2, gravity.dip_chi2_limit,
        gravity.predicted_heading_error_deg, gravity.predicted_heading_error_noise_deg,
        gravity.reason.c_str());
  }
  if (gyroscope.attempted) {
    const Gyroscope& g = gyroscope;
    out << internal::printf_string(
        "gyroscope-aided fit: %s, %lld pairs, delay %.3g ms (sigma %.2g), bias (%.3g, "
        "%.3g, %.3g) rad/s, pair residual %.3g %%, shift %.3g deg (limit %.3g): %s\n",
        g.status.c_str(), static_cast<long long>(g.pairs), g.delay_ms, g.delay_sigma_ms,
        g.bias_radps.x(), g.bias_radps.y(), g.bias_radps.z(), g.pair_residual_percent,
        g.shift_deg, g.shift_limit_deg, g.reason.c_str());
  }
  for (const std::string& warning : warnings) out << "warning: " << warning << "\n";
  return out.str();
}

}  // namespace magcal
