#include "exports.h"

#include <cstdio>
#include <iostream>
#include <string>

#include "magcal/apply.h"
#include "magcal/export.h"
#include "magcal/json.h"
#include "magcal/plot.h"

namespace magcal_fit {

bool write_c_header(const FitResult& result, std::string* header, std::string* error) {
  const magcal::ExportInfo info =
      magcal::export_info(*result.summary, magcal::utc_now_iso8601());
  return magcal::to_c_header(result.summary->calibration, info, header, error);
}

bool make_plot(const FitResult& result, std::string* svg, std::string* error) {
  const magcal::FitSummary& summary = *result.summary;
  magcal::PlotOptions options;
  options.title =
      "magcal fit: " + (result.input == "-" ? std::string("<stdin>") : result.input);
  char subtitle[200];
  std::snprintf(
      subtitle, sizeof(subtitle),
      "%s model; RMS |h| error %.3g %% -> %.3g %%; predicted heading error %.2g deg",
      magcal::to_string(summary.model), summary.rms_before_percent,
      summary.rms_after_percent, summary.predicted_heading_error_deg);
  options.subtitle = subtitle;
  return magcal::plot_svg(result.samples->raw, summary.calibration, options, svg, error);
}

int run_apply(const std::string& calibration_path, const std::string& input,
              const magcal::ReadOptions& read_options) {
  magcal::Calibration calibration;
  std::string error;
  if (!magcal::load_calibration(calibration_path, &calibration, &error)) {
    // load_calibration's message already names the file ("cannot open 'CAL': ...",
    // "CAL: field 'offset' ..."): print it as is, so the path appears once.
    std::fprintf(stderr, "magcal_fit: %s\n", error.c_str());
    return 1;
  }
  std::ios::sync_with_stdio(false);
  const magcal::ReadReport report =
      magcal::apply_calibration(input, read_options, calibration, std::cout);
  const std::string name = input == "-" ? "<stdin>" : input;
  if (!report.ok()) {
    std::fprintf(stderr, "magcal_fit: %s: %s\n", name.c_str(), report.message.c_str());
    return 1;
  }
  if (!report.message.empty()) {
    std::fprintf(stderr, "magcal_fit: %s: warning: %s\n", name.c_str(),
                 report.message.c_str());
  }
  return 0;
}

}  // namespace magcal_fit
