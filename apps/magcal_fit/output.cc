#include "output.h"

#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "cli.h"
#include "exports.h"
#include "magcal/json.h"
#include "magcal/version.h"
#include "text.h"

namespace magcal_fit {
namespace {

using magcal_apps::format;

// " uT", or " (raw units)" when the input did not say.
std::string units_suffix(const std::string& units, const char* unknown) {
  return units.empty() ? std::string(" ") + unknown : " " + units;
}

// "102, 202, 302", at most kMaxListedLines of them, then " and N more".
std::string line_list(const std::vector<std::int64_t>& indices,
                      const std::vector<std::int64_t>& line_numbers) {
  std::string out;
  std::size_t listed = 0;
  for (const std::int64_t i : indices) {
    if (listed == kMaxListedLines) break;
    if (i < 0 || static_cast<std::size_t>(i) >= line_numbers.size()) continue;
    out += (listed++ == 0 ? "" : ", ") +
           std::to_string(line_numbers[static_cast<std::size_t>(i)]);
  }
  if (indices.size() > listed) {
    out += " and " + std::to_string(indices.size() - listed) + " more";
  }
  return out;
}

// "accelerometer:  used (joint fit of the magnitude and the dip): dip 60 deg, ..." or
// why it was not; empty without an accelerometer or with --no-accel.
std::string accelerometer_line(const magcal::FitSummary& summary) {
  const magcal::FitSummary::Gravity& g = summary.gravity;
  if (!g.attempted) return "";
  std::string out =
      "accelerometer:  " + std::string(g.used ? "used" : "not used") +
      " for the calibration (joint fit of the magnitude and the dip: " + g.status + ", " +
      std::to_string(g.static_samples) + " static samples)";
  if (g.used) {
    out += "\n                dip " + format("%.3g", g.dip_deg) + " deg" +
           (g.dip_given ? " (given)" : "") + ", misalignment " +
           format("%.2g", g.misalignment_deg) + " deg (sigma " +
           format("%.2g", g.misalignment_sigma_deg) + "), dip chi2 " +
           format("%.3g", g.dip_chi2) + " (limit " + format("%.3g", g.dip_chi2_limit) +
           ")";
  }
  const std::string prefix = g.used ? "used: " : "not used: ";
  const std::string why =
      g.reason.rfind(prefix, 0) == 0 ? g.reason.substr(prefix.size()) : g.reason;
  return out + "\n                " + why + "\n";
}

// "gyroscope:      used (pairs 5400, timing -10.7 ms +- 0.2, bias (0.01, -0.02, 0.005)
// rad/s, shift 0.4 deg of 1.2 allowed)" or "not used: " and why; empty without a
// gyroscope and a time column, or with --no-gyro.
std::string gyroscope_line(const magcal::FitSummary& summary) {
  const magcal::FitSummary::Gyroscope& g = summary.gyroscope;
  if (!g.attempted) return "";
  if (g.used) {
    return "gyroscope:      used (pairs " + std::to_string(g.pairs) + ", timing " +
           format("%.3g", g.delay_ms) + " ms +- " + format("%.2g", g.delay_sigma_ms) +
           ", bias (" + format("%.3g", g.bias_radps.x()) + ", " +
           format("%.3g", g.bias_radps.y()) + ", " + format("%.3g", g.bias_radps.z()) +
           ") rad/s, shift " + format("%.2g", g.shift_deg) + " deg of " +
           format("%.2g", g.shift_limit_deg) + " allowed)\n";
  }
  const std::string prefix = "not used: ";
  std::string why =
      g.reason.rfind(prefix, 0) == 0 ? g.reason.substr(prefix.size()) : g.reason;
  if (why.empty()) why = g.status;
  return "gyroscope:      not used: " + why + "\n";
}

bool text_format(const FitResult& result, std::string* text, std::string*) {
  *text = write_text(result);
  return true;
}

bool json_format(const FitResult& result, std::string* text, std::string*) {
  *text = write_json(result);
  return true;
}

}  // namespace

std::string write_text(const FitResult& result) {
  const magcal::ReadReport& read = *result.read_report;
  const magcal::FitSummary& summary = *result.summary;
  const magcal::Calibration& c = summary.calibration;
  const std::string raw_units = units_suffix(c.raw_units, "(raw units)");
  const std::string field_units = units_suffix(c.field_units, "(calibrated units)");
  std::string out;
  out += "magcal_fit " + std::string(magcal::version()) + ": " +
         magcal_apps::display_name(result.input) + "\n";
  out += "samples:        " + std::to_string(summary.samples_used) + " used, " +
         std::to_string(read.lines_skipped) + " skipped";
  if (read.subsampled) {
    out += ", " + std::to_string(read.samples_read) + " read (subsampled, --max-samples)";
  }
  out += "\n";
  if (!read.layout.empty()) out += "input:          " + read.layout + "\n";
  if (read.accel_file) {
    const magcal::AccelFileReport& a = *read.accel_file;
    out += "accel file:     " + a.path + ": " + a.layout + "; " +
           std::to_string(a.matched) + " of " + std::to_string(read.samples_read) +
           " magnetometer samples matched by time\n";
  }
  std::string unused;
  for (const magcal::SensorColumns& c : read.sensor_columns) {
    if (!c.used) unused += (unused.empty() ? "" : "; ") + c.Describe();
  }
  if (!unused.empty()) out += "not used:       " + unused + "\n";
  out += "model:          " + std::string(magcal::to_string(summary.model));
  const bool by_default = !result.model_given && summary.model_reason == "requested";
  const std::string reason = by_default ? "default" : summary.model_reason;
  if (!reason.empty()) out += " (" + reason + ")";
  out += "\n";
  out += "offset b:      ";
  for (int i = 0; i < 3; ++i) out += format(" %12.6g", c.offset[i]);
  out += raw_units + "\n";
  for (int r = 0; r < 3; ++r) {
    out += r == 0 ? "soft-iron W:   " : "               ";
    for (int col = 0; col < 3; ++col) out += format(" %12.6f", c.soft_iron(r, col));
    out += "\n";
  }
  out += "field strength: " + format("%.6g", c.field_strength) + field_units + "\n";
  out += "RMS |h|-field:  before " + format("%.4g", summary.rms_before) + raw_units +
         " (" + format("%.3g", summary.rms_before_percent) + " %), after " +
         format("%.4g", summary.rms_after) + field_units + " (" +
         format("%.3g", summary.rms_after_percent) + " %)\n";
  if (summary.predicted_heading_error_deg > 0.0) {
    out += "heading error:  " + format("%.3g", summary.predicted_heading_error_deg) +
           " deg RMS (predicted, over " + magcal::to_string(summary.heading_envelope);
    if (summary.model_error_deg > 0.0) {
      out += "; model error " + format("%.3g", summary.model_error_deg) + " deg of it";
    }
    out += ")\n";
    out += "                visited directions " +
           format("%.3g", summary.predicted_heading_error_visited_deg) +
           " deg, whole sphere " +
           format("%.3g", summary.predicted_heading_error_sphere_deg) +
           " deg, noise alone " +
           format("%.3g", summary.predicted_heading_error_noise_deg) + " deg\n";
    out += "inclination:    " + format("%.3g", summary.inclination_deg) + " deg (" +
           magcal::to_string(summary.inclination_source);
    if (summary.static_samples > 0) {
      out +=
          ", " + std::to_string(summary.static_samples) + " static accelerometer samples";
    }
    out += ")\n";
  }
  if (summary.stability_checked) {
    out += "stability:      refits on halves differ by " +
           format("%.3g", summary.refit_difference_deg) + " deg (" +
           format("%.3g", summary.refit_predicted_deg) + " deg predicted, ratio " +
           format("%.3g", summary.refit_ratio) + ")\n";
  }
  out += accelerometer_line(summary);
  out += gyroscope_line(summary);
  out += "weighting:      " + std::string(magcal::to_string(summary.weighting)) + " (" +
         format("%.0f", summary.effective_samples) + " effective samples)\n";
  if (summary.coverage.cells > 0) {
    out += "coverage:       " + format("%.0f", 100.0 * summary.coverage.fraction) +
           " % of " + std::to_string(summary.coverage.cells) + " cells";
    if (!summary.coverage.hints.empty())
      out += " (" + summary.coverage.hints.front() + ")";
    out += "\n";
  }
  if (!summary.message.empty()) out += "note:           " + summary.message + "\n";
  if (result.verbose) {
    const std::vector<std::int64_t>& lines = result.samples->line_numbers;
    if (!summary.outlier_indices.empty()) {
      out += "outlier lines:  " + line_list(summary.outlier_indices, lines) + "\n";
    }
    if (!summary.saturated_indices.empty()) {
      out += "saturated lines: " + line_list(summary.saturated_indices, lines) + "\n";
    }
    out += "\n" + summary.BriefReport();
    if (!summary.solver_report.empty()) out += summary.solver_report + "\n";
    for (const magcal::LineError& e : read.errors) {
      out += "skipped line " + std::to_string(e.line) + ": " + e.reason + "\n";
    }
    if (read.accel_file) {
      for (const magcal::LineError& e : read.accel_file->errors) {
        out +=
            "skipped accel file line " + std::to_string(e.line) + ": " + e.reason + "\n";
      }
    }
  }
  return out;
}

std::string write_json(const FitResult& result) {
  return magcal::to_json(result.summary->calibration, result.summary, result.read_report,
                         result.samples);
}

const std::vector<OutputFormat>& output_formats() {
  static const std::vector<OutputFormat> kFormats = {
      {"text", "short human report (default)", text_format},
      {"json", "the calibration JSON, as -o writes it", json_format},
      {"c-header", "a C header of floats for firmware (as magcal/export.h describes)",
       write_c_header},
  };
  return kFormats;
}

const OutputFormat* find_output_format(const std::string& name) {
  for (const OutputFormat& f : output_formats()) {
    if (name == f.name) return &f;
  }
  return nullptr;
}

}  // namespace magcal_fit
