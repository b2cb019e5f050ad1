#include "magcal/apply.h"

#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>

#include "read_internal.h"

namespace magcal {

ReadReport apply_calibration(std::istream& input, const ReadOptions& options,
                             const Calibration& calibration, std::ostream& output) {
  std::string error;
  if (!calibration.Validate(&error)) {
    ReadReport report;
    report.status = ReadReport::Status::kInvalidOptions;
    report.message = "invalid calibration: " + error;
    return report;
  }
  const std::string& units =
      calibration.field_units.empty() ? calibration.raw_units : calibration.field_units;
  // Only name characters, so that the header stays one CSV field per column.
  std::string suffix;
  for (char c : units) {
    if (std::isalnum(static_cast<unsigned char>(c)) || c == '_') suffix += c;
  }
  if (!suffix.empty()) suffix = "_" + suffix;
  bool header_written = false;
  bool write_failed = false;
  // A refusal found while streaming (units, a non-finite row): stops the reader.
  std::string refusal;
  std::string warning;
  Samples names;
  char text[160];
  const internal::SampleSink sink = [&](const Eigen::Vector3d& raw, std::int64_t line,
                                        double time_s) {
    // The layout (and so whether there is a time column, and the units the header
    // names) is known at the first sample.
    const bool has_time = !std::isnan(time_s);
    if (!header_written) {
      if (!calibration.raw_units.empty() && !names.units.empty() &&
          names.units != calibration.raw_units) {
        refusal = "the calibration was fitted on data in '" + calibration.raw_units +
                  "' (its raw_units) but the input's columns are in '" + names.units +
                  "': fit a calibration on data in '" + names.units +
                  "', or convert the input to '" + calibration.raw_units + "'";
        return false;
      }
      if (!calibration.raw_units.empty() && names.units.empty()) {
        warning = "the input's columns do not name units; the calibration expects '" +
                  calibration.raw_units + "'";
      }
      output << "line" << (has_time ? ",t_s" : "") << ",mag_x" << suffix << ",mag_y"
             << suffix << ",mag_z" << suffix << "\n";
      header_written = true;
    }
    const Eigen::Vector3d h = calibration.apply(raw);
    if (!h.allFinite()) {
      // Validate() bounds the calibration, but a raw value beyond ReadOptions'
      // default max_abs_value can still overflow double.
      std::snprintf(text, sizeof(text), "(%g, %g, %g)", raw.x(), raw.y(), raw.z());
      refusal = "line " + std::to_string(line) + ": the calibrated sample of " + text +
                " is not finite (beyond the range of double)";
      return false;
    }
    int length = std::snprintf(text, sizeof(text), "%lld", static_cast<long long>(line));
    if (has_time)
      length += std::snprintf(text + length, sizeof(text) - length, ",%.9g", time_s);
    length += std::snprintf(text + length, sizeof(text) - length, ",%.9g,%.9g,%.9g\n",
                            h.x(), h.y(), h.z());
    output.write(text, length);
    write_failed = !output;
    return !write_failed;
  };
  ReadReport report = internal::read_samples_streaming(input, options, sink, &names);
  output.flush();
  if (!refusal.empty()) {
    report.status = ReadReport::Status::kMalformed;
    report.message = refusal;
    return report;
  }
  if (report.ok() && !warning.empty()) {
    report.message = report.message.empty() ? warning : warning + "; " + report.message;
  }
  if (write_failed || !output) {
    report.status = ReadReport::Status::kIoError;
    report.message = "cannot write the calibrated samples (after input line " +
                     std::to_string(report.lines_total) + ")";
  }
  return report;
}

ReadReport apply_calibration(const std::string& path, const ReadOptions& options,
                             const Calibration& calibration, std::ostream& output) {
  if (path == "-") return apply_calibration(std::cin, options, calibration, output);
  ReadReport report;
  report.status = ReadReport::Status::kIoError;
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    report.message = "cannot read '" + path + "': it is a directory";
    return report;
  }
  std::ifstream file(path, std::ios::binary);
  if (!file) {
    report.message = "cannot open '" + path + "': " + std::strerror(errno);
    return report;
  }
  return apply_calibration(file, options, calibration, output);
}

}  // namespace magcal
