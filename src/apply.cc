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
  char text[160];
  const internal::SampleSink sink = [&](const Eigen::Vector3d& raw, std::int64_t line,
                                        double time_s) {
    // The layout (and so whether there is a time column) is known at the first sample.
    const bool has_time = !std::isnan(time_s);
    if (!header_written) {
      output << "line" << (has_time ? ",t_s" : "") << ",mag_x" << suffix << ",mag_y"
             << suffix << ",mag_z" << suffix << "\n";
      header_written = true;
    }
    const Eigen::Vector3d h = calibration.apply(raw);
    int length = std::snprintf(text, sizeof(text), "%lld", static_cast<long long>(line));
    if (has_time)
      length += std::snprintf(text + length, sizeof(text) - length, ",%.9g", time_s);
    length += std::snprintf(text + length, sizeof(text) - length, ",%.9g,%.9g,%.9g\n",
                            h.x(), h.y(), h.z());
    output.write(text, length);
    write_failed = !output;
    return !write_failed;
  };
  Samples names;
  ReadReport report = internal::read_samples_streaming(input, options, sink, &names);
  output.flush();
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
