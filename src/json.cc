// Calibration JSON, written and read with nlohmann-json (kept out of the public headers).
// The format is documented in docs/json_format.md.
#include "magcal/json.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "magcal/version.h"

namespace magcal {
namespace internal {
namespace {

using Json = nlohmann::json;
// The writer keeps the keys in the documented order ("format" first).
using OrderedJson = nlohmann::ordered_json;

// A calibration is a few hundred bytes, a full report with covariance a few KiB. 1 MiB
// refuses a wrong file (a log passed as --apply) before it is parsed.
constexpr std::size_t kMaxCalibrationBytes = std::size_t{1} << 20;
// The format nests three deep (object, soft_iron, row), the report four. Deeper input is
// not ours; refusing it bounds the parser's work on hostile files.
constexpr int kMaxDepth = 16;

// The JSON's model names are FitOptions' (to_string(Model)); its status names are its own
// (snake case), kept here: the format, not the C++ spelling, is the contract.
const char* model_name(Model model) { return magcal::to_string(model); }

const char* status_name(FitStatus status) {
  switch (status) {
    case FitStatus::kOk:
      return "ok";
    case FitStatus::kInvalidOptions:
      return "invalid_options";
    case FitStatus::kTooFewSamples:
      return "too_few_samples";
    case FitStatus::kDegenerate:
      return "degenerate";
    case FitStatus::kNotEllipsoid:
      return "not_ellipsoid";
    case FitStatus::kNoConvergence:
      return "no_convergence";
    case FitStatus::kIllConditioned:
      return "ill_conditioned";
    case FitStatus::kHeadingErrorTooLarge:
      return "heading_error_too_large";
  }
  return "unknown";
}

// Non-finite numbers have no JSON spelling: they are written as null.
Json number(double value) { return std::isfinite(value) ? Json(value) : Json(nullptr); }

Json vector3(const Eigen::Vector3d& v) {
  return Json::array({number(v.x()), number(v.y()), number(v.z())});
}

// ReadReport::sensor_columns: one object per group, in column order.
OrderedJson sensor_columns(const std::vector<SensorColumns>& groups) {
  OrderedJson out = OrderedJson::array();
  for (const SensorColumns& c : groups) {
    OrderedJson g;
    g["sensor"] = to_string(c.sensor);
    g["names"] = c.names;
    g["columns"] = c.columns;
    g["units"] = c.units;
    g["used"] = c.used;
    out.push_back(g);
  }
  return out;
}

Json matrix(const Eigen::MatrixXd& m) {
  Json rows = Json::array();
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    Json row = Json::array();
    for (Eigen::Index c = 0; c < m.cols(); ++c) row.push_back(number(m(r, c)));
    rows.push_back(row);
  }
  return rows;
}

// Like dump(2), but an array of numbers or strings stays on one line, so a matrix reads
// as rows. Invalid UTF-8 (a header of binary garbage) is replaced, never thrown about.
std::string pretty(const OrderedJson& j, int indent) {
  auto scalar = [](const OrderedJson& v) {
    return v.dump(-1, ' ', false, OrderedJson::error_handler_t::replace);
  };
  const std::string pad(static_cast<std::size_t>(indent) + 2, ' ');
  if (j.is_object()) {
    if (j.empty()) return "{}";
    std::string out = "{";
    bool first = true;
    for (const auto& item : j.items()) {
      out += (first ? "\n" : ",\n") + pad + scalar(OrderedJson(item.key())) + ": " +
             pretty(item.value(), indent + 2);
      first = false;
    }
    return out + "\n" + std::string(static_cast<std::size_t>(indent), ' ') + "}";
  }
  if (j.is_array()) {
    const bool flat = std::none_of(
        j.begin(), j.end(), [](const OrderedJson& e) { return e.is_structured(); });
    std::string out = "[";
    bool first = true;
    for (const auto& e : j) {
      if (flat) {
        out += (first ? "" : ", ") + scalar(e);
      } else {
        out += (first ? "\n" : ",\n") + pad + pretty(e, indent + 2);
      }
      first = false;
    }
    if (!flat && !j.empty())
      out += "\n" + std::string(static_cast<std::size_t>(indent), ' ');
    return out + "]";
  }
  return scalar(j);
}

// Deepest nesting of [ and { outside strings; stops counting past kMaxDepth.
int nesting_depth(const std::string& text) {
  int depth = 0, deepest = 0;
  bool in_string = false, escaped = false;
  for (char c : text) {
    if (in_string) {
      if (escaped) {
        escaped = false;
      } else if (c == '\\') {
        escaped = true;
      } else if (c == '"') {
        in_string = false;
      }
      continue;
    }
    if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      deepest = std::max(deepest, ++depth);
      if (deepest > kMaxDepth) return deepest;
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
  return deepest;
}

bool fail(std::string* error, const std::string& why) {
  if (error != nullptr) *error = why;
  return false;
}

bool read_finite(const Json& value, const std::string& name, double* out,
                 std::string* error) {
  if (!value.is_number()) {
    return fail(error, "field '" + name + "' must be a number, got " +
                           std::string(value.type_name()));
  }
  *out = value.get<double>();
  if (!std::isfinite(*out)) return fail(error, "field '" + name + "' is not finite");
  return true;
}

bool read_string(const Json& object, const char* name, std::string* out,
                 std::string* error) {
  const auto it = object.find(name);
  if (it == object.end() || it->is_null()) return true;  // optional
  if (!it->is_string()) {
    return fail(error, std::string("field '") + name + "' must be a string, got " +
                           it->type_name());
  }
  *out = it->get<std::string>();
  return true;
}

// A 3x3 matrix as 3 rows of 3 finite numbers; errors name `name[r][c]`.
bool read_matrix3(const Json& value, const std::string& name, Eigen::Matrix3d* out,
                  std::string* error) {
  if (!value.is_array() || value.size() != 3) {
    return fail(error, "field '" + name + "' must be a 3x3 array of arrays (3 rows)");
  }
  for (int r = 0; r < 3; ++r) {
    const Json& row = value[r];
    if (!row.is_array() || row.size() != 3) {
      return fail(error, "field '" + name + "[" + std::to_string(r) +
                             "]' must be an array of 3 numbers");
    }
    for (int col = 0; col < 3; ++col) {
      if (!read_finite(row[col],
                       name + "[" + std::to_string(r) + "][" + std::to_string(col) + "]",
                       &(*out)(r, col), error)) {
        return false;
      }
    }
  }
  return true;
}

// Version 2's optional "alignment", "dip_deg" and "dip_source" (null is absent). A
// version 1 file has none: there they are refused rather than ignored, since a magcal
// that knows only version 1 would apply the file without them.
bool read_alignment_and_dip(const Json& j, bool version2, Calibration* c,
                            std::string* error) {
  const auto present = [&j](const char* name) {
    const auto it = j.find(name);
    return it != j.end() && !it->is_null();
  };
  for (const char* name : {"alignment", "dip_deg", "dip_source"}) {
    if (!version2 && present(name)) {
      return fail(error, std::string("field '") + name + "' needs format '" +
                             kCalibrationFormatV2 + "' (this file says '" +
                             kCalibrationFormatV1 + "', which has no " + name + ")");
    }
  }
  if (present("alignment")) {
    Eigen::Matrix3d r;
    if (!read_matrix3(j["alignment"], "alignment", &r, error)) return false;
    c->alignment = r;
  }
  if (present("dip_deg") != present("dip_source")) {
    return fail(error, present("dip_deg")
                           ? "field 'dip_source' is missing: 'dip_deg' needs it "
                             "('estimated' or 'given')"
                           : "field 'dip_deg' is missing: 'dip_source' goes with it");
  }
  if (present("dip_deg")) {
    Dip dip;
    if (!read_finite(j["dip_deg"], "dip_deg", &dip.degrees, error)) return false;
    std::string source;
    if (!read_string(j, "dip_source", &source, error)) return false;
    if (source == to_string(DipSource::kEstimated)) {
      dip.source = DipSource::kEstimated;
    } else if (source == to_string(DipSource::kGiven)) {
      dip.source = DipSource::kGiven;
    } else {
      return fail(error, "field 'dip_source' is '" + source +
                             "', expected 'estimated' or 'given'");
    }
    if (!(std::fabs(dip.degrees) <= 90.0)) {
      return fail(error, "field 'dip_deg' must be between -90 and 90 degrees");
    }
    c->dip = dip;
  }
  return true;
}

// FitSummary::Gyroscope, the gyroscope-aided fit (docs/json_format.md, "fit.gyroscope").
OrderedJson gyroscope_json(const FitSummary::Gyroscope& g) {
  OrderedJson gyroscope;
  gyroscope["attempted"] = g.attempted;
  gyroscope["used"] = g.used;
  gyroscope["status"] = g.status;
  gyroscope["reason"] = g.reason;
  gyroscope["pairs"] = g.pairs;
  gyroscope["delay_ms"] = number(g.delay_ms);
  gyroscope["delay_sigma_ms"] = number(g.delay_sigma_ms);
  gyroscope["bias_radps"] = vector3(g.bias_radps);
  gyroscope["pair_residual_percent"] = number(g.pair_residual_percent);
  gyroscope["shift_deg"] = number(g.shift_deg);
  gyroscope["shift_limit_deg"] = number(g.shift_limit_deg);
  return gyroscope;
}

// The fit's predicted errors, the attitudes and inclination they are for, its weighting
// and its residual's structure (docs/json_format.md).
void write_uncertainty(const FitSummary& summary, OrderedJson* f) {
  (*f)["predicted_heading_error_deg"] = number(summary.predicted_heading_error_deg);
  (*f)["heading_envelope"] = magcal::to_string(summary.heading_envelope);
  (*f)["predicted_heading_error_visited_deg"] =
      number(summary.predicted_heading_error_visited_deg);
  (*f)["predicted_heading_error_sphere_deg"] =
      number(summary.predicted_heading_error_sphere_deg);
  (*f)["predicted_heading_error_noise_deg"] =
      number(summary.predicted_heading_error_noise_deg);
  (*f)["predicted_direction_error_deg"] = number(summary.predicted_direction_error_deg);
  (*f)["predicted_direction_error_noise_deg"] =
      number(summary.predicted_direction_error_noise_deg);
  (*f)["model_error_deg"] = number(summary.model_error_deg);
  (*f)["inclination_deg"] = number(summary.inclination_deg);
  (*f)["inclination_source"] = magcal::to_string(summary.inclination_source);
  (*f)["static_samples"] = summary.static_samples;
  (*f)["weighting"] = magcal::to_string(summary.weighting);
  (*f)["effective_samples"] = number(summary.effective_samples);
  OrderedJson residual;
  residual["white_noise_sigma"] = number(summary.white_noise_sigma);
  residual["structured"] = number(summary.structured_residual);
  residual["correlation_samples"] = summary.residual_correlation_samples;
  residual["time_correlated"] = summary.time_correlated_structure;
  residual["repeatable"] = summary.repeatable_structure;
  (*f)["residual"] = residual;
  const FitSummary::Gravity& g = summary.gravity;
  OrderedJson gravity;
  gravity["attempted"] = g.attempted;
  gravity["used"] = g.used;
  gravity["status"] = g.status;
  gravity["reason"] = g.reason;
  gravity["dip_deg"] = number(g.dip_deg);
  gravity["dip_given"] = g.dip_given;
  gravity["misalignment_deg"] = number(g.misalignment_deg);
  gravity["misalignment_sigma_deg"] = number(g.misalignment_sigma_deg);
  gravity["dip_chi2"] = number(g.dip_chi2);
  gravity["dip_chi2_limit"] = number(g.dip_chi2_limit);
  gravity["static_samples"] = g.static_samples;
  gravity["predicted_heading_error_deg"] = number(g.predicted_heading_error_deg);
  gravity["predicted_heading_error_noise_deg"] =
      number(g.predicted_heading_error_noise_deg);
  (*f)["gravity"] = gravity;
  (*f)["gyroscope"] = gyroscope_json(summary.gyroscope);
  OrderedJson stability;
  stability["checked"] = summary.stability_checked;
  stability["refit_difference_deg"] = number(summary.refit_difference_deg);
  stability["refit_predicted_deg"] = number(summary.refit_predicted_deg);
  stability["refit_ratio"] = number(summary.refit_ratio);
  (*f)["stability"] = stability;
}

}  // namespace
}  // namespace internal

std::string to_json(const Calibration& calibration, const FitSummary* summary,
                    const ReadReport* read_report, const Samples* samples) {
  using internal::number;
  using Json = internal::OrderedJson;
  Json j;
  j["format"] = calibration_format(calibration);
  j["offset"] = internal::vector3(calibration.offset);
  j["soft_iron"] = internal::matrix(calibration.soft_iron);
  if (calibration.alignment) j["alignment"] = internal::matrix(*calibration.alignment);
  j["field_strength"] = number(calibration.field_strength);
  if (calibration.dip) {
    j["dip_deg"] = number(calibration.dip->degrees);
    j["dip_source"] = to_string(calibration.dip->source);
  }
  j["raw_units"] = calibration.raw_units;
  j["field_units"] = calibration.field_units;
  j["generator"] = std::string("magcal ") + version();
  if (summary != nullptr) {
    Json f;
    f["status"] = internal::status_name(summary->status);
    f["message"] = summary->message;
    f["warnings"] = summary->warnings;
    f["model"] = internal::model_name(summary->model);
    f["model_reason"] = summary->model_reason;
    f["samples_used"] = summary->samples_used;
    f["rms_before"] = number(summary->rms_before);
    f["rms_before_percent"] = number(summary->rms_before_percent);
    f["rms_after"] = number(summary->rms_after);
    f["rms_after_percent"] = number(summary->rms_after_percent);
    f["noise_sigma"] = number(summary->noise_sigma);
    f["loss_scale"] = number(summary->loss_scale);
    // Input lines of the flagged samples: indices are columns of samples->raw.
    auto lines = [samples](const std::vector<std::int64_t>& indices) {
      Json out = Json::array();
      for (const std::int64_t i : indices) {
        if (i >= 0 && static_cast<std::size_t>(i) < samples->line_numbers.size()) {
          out.push_back(samples->line_numbers[static_cast<std::size_t>(i)]);
        }
      }
      return out;
    };
    f["outliers"] = summary->outlier_indices.size();
    if (samples != nullptr) f["outlier_lines"] = lines(summary->outlier_indices);
    f["saturated"] = summary->saturated_indices.size();
    if (samples != nullptr) f["saturated_lines"] = lines(summary->saturated_indices);
    f["saturation"] = summary->saturation;
    f["iterations"] = summary->iterations;
    f["termination"] = summary->termination;
    internal::write_uncertainty(*summary, &f);
    Json coverage;
    coverage["fraction"] = number(summary->coverage.fraction);
    coverage["cells"] = summary->coverage.cells;
    coverage["cells_covered"] = summary->coverage.cells_covered;
    coverage["hints"] = summary->coverage.hints;
    f["coverage"] = coverage;
    f["covariance_parameters"] = {"b_x",  "b_y",  "b_z",  "W_xx", "W_xy",
                                  "W_xz", "W_yy", "W_yz", "W_zz"};
    f["covariance"] = internal::matrix(summary->covariance);
    j["fit"] = f;
  }
  if (read_report != nullptr) {
    Json r;
    r["lines_total"] = read_report->lines_total;
    r["samples_read"] = read_report->samples_read;
    r["samples_kept"] = read_report->samples_kept;
    r["lines_skipped"] = read_report->lines_skipped;
    r["subsampled"] = read_report->subsampled;
    r["layout"] = read_report->layout;
    r["message"] = read_report->message;
    Json errors = Json::array();
    for (const LineError& e : read_report->errors) {
      errors.push_back({{"line", e.line}, {"reason", e.reason}});
    }
    r["errors"] = errors;
    r["columns"] = internal::sensor_columns(read_report->sensor_columns);
    if (read_report->accel_file) {
      const AccelFileReport& a = *read_report->accel_file;
      Json f;
      f["path"] = a.path;
      f["layout"] = a.layout;
      f["lines_total"] = a.lines_total;
      f["samples_read"] = a.samples_read;
      f["lines_skipped"] = a.lines_skipped;
      Json file_errors = Json::array();
      for (const LineError& e : a.errors) {
        file_errors.push_back({{"line", e.line}, {"reason", e.reason}});
      }
      f["errors"] = file_errors;
      f["columns"] = internal::sensor_columns(a.sensor_columns);
      f["first_time_s"] = number(a.first_time_s);
      f["last_time_s"] = number(a.last_time_s);
      f["matched"] = a.matched;
      f["before_start"] = a.before_start;
      f["after_end"] = a.after_end;
      f["in_gaps"] = a.in_gaps;
      f["without_time"] = a.without_time;
      r["accel_file"] = f;
    }
    j["input"] = r;
  }
  return internal::pretty(j, 0) + "\n";
}

bool calibration_from_json(const std::string& text, Calibration* calibration,
                           std::string* error) {
  using internal::fail;
  using internal::Json;
  if (text.size() > internal::kMaxCalibrationBytes) {
    return fail(error, "too large for a calibration (" + std::to_string(text.size()) +
                           " bytes, at most " +
                           std::to_string(internal::kMaxCalibrationBytes) + ")");
  }
  if (internal::nesting_depth(text) > internal::kMaxDepth) {
    return fail(error, "not a calibration: JSON nested more than " +
                           std::to_string(internal::kMaxDepth) + " deep");
  }
  Json j;
  try {
    j = Json::parse(text);
  } catch (const Json::exception& e) {
    // parse_error, or out_of_range for a number beyond double ("1e999").
    std::string what = e.what();
    const std::size_t at = what.find("] ");
    if (at != std::string::npos) what = what.substr(at + 2);
    return fail(error, "not valid JSON: " + what);
  }
  if (!j.is_object()) {
    return fail(error, std::string("top level must be an object, got ") + j.type_name());
  }

  const auto format = j.find("format");
  if (format == j.end()) return fail(error, "missing field 'format'");
  if (!format->is_string()) return fail(error, "field 'format' must be a string");
  const std::string version = format->get<std::string>();
  if (version != kCalibrationFormatV1 && version != kCalibrationFormatV2) {
    return fail(error, "field 'format' is '" + version + "', expected '" +
                           kCalibrationFormatV1 + "' or '" + kCalibrationFormatV2 + "'" +
                           (version.rfind("magcal-calibration/", 0) == 0
                                ? " (written by a newer magcal?)"
                                : ""));
  }

  Calibration c;
  const auto offset = j.find("offset");
  if (offset == j.end()) return fail(error, "missing field 'offset'");
  if (!offset->is_array() || offset->size() != 3) {
    return fail(error, "field 'offset' must be an array of 3 numbers");
  }
  for (int i = 0; i < 3; ++i) {
    if (!internal::read_finite((*offset)[i], "offset[" + std::to_string(i) + "]",
                               &c.offset[i], error)) {
      return false;
    }
  }

  const auto soft_iron = j.find("soft_iron");
  if (soft_iron == j.end()) return fail(error, "missing field 'soft_iron'");
  if (!internal::read_matrix3(*soft_iron, "soft_iron", &c.soft_iron, error)) return false;

  const auto field = j.find("field_strength");
  if (field == j.end()) return fail(error, "missing field 'field_strength'");
  if (!internal::read_finite(*field, "field_strength", &c.field_strength, error)) {
    return false;
  }
  if (!(c.field_strength > 0.0)) {
    return fail(error, "field 'field_strength' must be positive");
  }
  if (!internal::read_string(j, "raw_units", &c.raw_units, error) ||
      !internal::read_string(j, "field_units", &c.field_units, error)) {
    return false;
  }

  if (!internal::read_alignment_and_dip(j, version == kCalibrationFormatV2, &c, error)) {
    return false;
  }

  std::string why;
  if (!c.Validate(&why)) return fail(error, "invalid calibration: " + why);
  *calibration = c;
  return true;
}

bool load_calibration(const std::string& path, Calibration* calibration,
                      std::string* error) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    return internal::fail(error, "cannot read '" + path + "': it is a directory");
  }
  std::ifstream file(path, std::ios::binary);
  if (!file) {
    return internal::fail(error, "cannot open '" + path + "': " + std::strerror(errno));
  }
  // Read at most one byte past the limit, so a huge file is refused without slurping.
  std::string text(internal::kMaxCalibrationBytes + 1, '\0');
  file.read(text.data(), static_cast<std::streamsize>(text.size()));
  if (file.bad()) return internal::fail(error, "cannot read '" + path + "'");
  text.resize(static_cast<std::size_t>(file.gcount()));
  if (text.size() > internal::kMaxCalibrationBytes) {
    // Only limit + 1 bytes were read: the file system knows the real size (a pipe
    // does not).
    const std::uintmax_t size = std::filesystem::file_size(path, ec);
    const std::string how_large =
        ec ? "more than " + std::to_string(internal::kMaxCalibrationBytes)
           : std::to_string(size);
    return internal::fail(
        error, path + ": too large for a calibration (" + how_large + " bytes, at most " +
                   std::to_string(internal::kMaxCalibrationBytes) + ")");
  }
  std::string why;
  if (!calibration_from_json(text, calibration, &why)) {
    return internal::fail(error, path + ": " + why);
  }
  return true;
}

}  // namespace magcal
