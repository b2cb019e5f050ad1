// The Reader's lines, data and end. The header, the units row and the layouts without a
// header are in reader_layout.cc.
#include "reader.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <utility>

#include "accel_merge.h"
#include "fields.h"

namespace magcal::internal {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Why `field` (field index i, 0-based), which parse_number() read as `kind`, is not a
// value within max_abs_value. Precondition: it is not one (not kFinite, or kFinite
// beyond max_abs_value).
std::string value_problem(std::string_view field, std::size_t i, NumberKind kind,
                          double max_abs_value) {
  const std::string field_name = "field " + std::to_string(i + 1);
  switch (kind) {
    case NumberKind::kNotANumber:
      return field_name + " ('" + excerpt(field) + "') is not a number";
    case NumberKind::kNonFinite:
      return "non-finite value in " + field_name + " ('" + excerpt(field) + "')";
    case NumberKind::kOutOfRange:
      return "value in " + field_name + " ('" + excerpt(field) + "') out of range";
    case NumberKind::kFinite:
      break;
  }
  char limit[32];
  std::snprintf(limit, sizeof limit, "%g", max_abs_value);
  return "value in " + field_name + " ('" + excerpt(field) +
         "') out of range (|value| > " + limit + ")";
}

// "line 5: non-finite value...; line 9: ...; 12 more": at most three in a message, the
// rest are in ReadReport::errors.
std::string join_errors(const std::vector<LineError>& errors, std::int64_t total) {
  constexpr std::size_t kInMessage = 3;
  std::string text;
  std::size_t shown = 0;
  for (; shown < errors.size() && shown < kInMessage; ++shown) {
    if (!text.empty()) text += "; ";
    text += "line " + std::to_string(errors[shown].line) + ": " + errors[shown].reason;
  }
  if (total > static_cast<std::int64_t>(shown)) {
    text += "; " + std::to_string(total - static_cast<std::int64_t>(shown)) + " more";
  }
  return text;
}

// True for a UTF-16 byte-order mark at the start of `line`.
bool starts_utf16(std::string_view line) {
  return line.size() >= 2 && ((static_cast<unsigned char>(line[0]) == 0xFF &&
                               static_cast<unsigned char>(line[1]) == 0xFE) ||
                              (static_cast<unsigned char>(line[0]) == 0xFE &&
                               static_cast<unsigned char>(line[1]) == 0xFF));
}

}  // namespace

Reader::Reader(const ReadOptions& options, Role role, ReadReport* report,
               Samples* samples, const RowSink* sink, AccelMerge* merge)
    : options_(options),
      role_(role),
      report_(*report),
      samples_(*samples),
      subsampler_(sink != nullptr ? 0 : options.max_samples),
      sink_(sink),
      merge_(merge) {
  if (role == Role::kMagnetometer) {
    request_.primary = Sensor::kMagnetometer;
    request_.primary_choice = column_choice(options.columns);
    // With an accelerometer file, this log's accelerometer and gyroscope are not read.
    request_.want_accel = merge == nullptr;
    request_.want_gyro = merge == nullptr;
    request_.accel_choice = column_choice(options.accel_columns);
  } else {
    request_.primary = Sensor::kAccelerometer;
    request_.primary_choice = column_choice(options.accel_columns);
    request_.want_accel = false;
    request_.want_gyro = true;
  }
  request_.gyro_choice = column_choice(options.gyro_columns);
}

const char* Reader::PrimaryName() const { return to_string(request_.primary); }

bool Reader::Fail(ReadReport::Status status, std::string message) {
  report_.status = status;
  report_.message = std::move(message);
  return false;
}

bool Reader::Malformed(std::string reason, ReadReport::Status strict_status) {
  ++report_.lines_skipped;
  if (options_.strict) {
    report_.status = strict_status;
    report_.message = "line " + std::to_string(line_number_) + ": " + reason +
                      " (strict mode: no malformed line allowed)";
    report_.errors.push_back({line_number_, std::move(reason)});
    return false;
  }
  if (static_cast<int>(report_.errors.size()) < options_.max_reported_errors) {
    report_.errors.push_back({line_number_, std::move(reason)});
  }
  return true;
}

std::string Reader::NamedColumns() const {
  const std::vector<std::string>& names = request_.primary_choice.names;
  return std::string(role_ == Role::kAccelFile ? "accel_columns " : "columns ") +
         names[0] + "," + names[1] + "," + names[2];
}

bool Reader::CheckLeadingCounter(const std::vector<std::string_view>& fields,
                                 bool decimal_comma) {
  // A time or counter never decreases; x, y, z, temperature (say) does within a few
  // lines of a turning sensor. Fitting y, z, temperature would fail as "coplanar",
  // blaming the user: stop here and ask instead.
  double leading = 0.0;
  if (parse_number(fields[0], decimal_comma, &leading) != NumberKind::kFinite)
    return true;
  if (last_leading_ && leading < *last_leading_) {
    char previous[32];
    std::snprintf(previous, sizeof previous, "%.10g", *last_leading_);
    return Fail(
        ReadReport::Status::kBadColumns,
        "line " + std::to_string(line_number_) + " has " + std::to_string(fields.size()) +
            " numeric columns and no header, and column 1 decreases there (from " +
            previous + " on line " + std::to_string(last_leading_line_) + " to " +
            excerpt(fields[0]) +
            "), so it is not a timestamp or counter: choose the magnetometer "
            "columns with --columns (e.g. --columns 1,2,3 when the 4th is a "
            "temperature)");
  }
  last_leading_ = leading;
  last_leading_line_ = line_number_;
  return true;
}

bool Reader::ParseTime(const std::vector<std::string_view>& fields, bool decimal_comma,
                       double* time, std::string* problem) {
  *time = kNaN;
  if (!layout_->time) return true;
  const std::size_t i = *layout_->time;
  double t = 0.0;
  const NumberKind kind = i < fields.size() ? parse_number(fields[i], decimal_comma, &t)
                                            : NumberKind::kNotANumber;
  if (kind == NumberKind::kFinite) *time = t * layout_->time_scale;
  if (role_ != Role::kAccelFile) {
    if (kind != NumberKind::kFinite) all_times_ = false;
    return true;
  }
  // The accelerometer file is merged by time: a row without one, or before the last,
  // cannot be placed.
  if (kind != NumberKind::kFinite) {
    *problem = i < fields.size() ? "time " + value_problem(fields[i], i, kind, 0.0)
                                 : "no time (field " + std::to_string(i + 1) + ")";
    return false;
  }
  if (last_time_ && *time < *last_time_) {
    char text[96];
    std::snprintf(text, sizeof text, "time %.9g s is before the %.9g s of line %lld",
                  *time, *last_time_, static_cast<long long>(last_time_line_));
    *problem = text;
    return false;
  }
  return true;
}

bool Reader::ParseData(const std::vector<std::string_view>& fields,
                       std::string_view line) {
  const Layout& layout = *layout_;
  ++data_lines_;
  if (!report_.header_line.empty() && line == report_.header_line &&
      report_.header_line_number > 0) {
    return Malformed("repeated header line", ReadReport::Status::kMalformed);
  }
  if (fields.size() < layout.min_fields) {
    return Malformed(std::to_string(fields.size()) +
                         (fields.size() == 1 ? " field" : " fields") +
                         ", expected at least " + std::to_string(layout.min_fields) +
                         (layout.min_fields == 3 ? " numeric" : ""),
                     ReadReport::Status::kMalformed);
  }
  const bool decimal_comma = layout.separator == ';';
  Row row;
  row.line = line_number_;
  for (int a = 0; a < 3; ++a) {
    const std::size_t i = layout.primary[a];
    const NumberKind kind = parse_number(fields[i], decimal_comma, &row.primary[a]);
    if (kind != NumberKind::kFinite ||
        std::abs(row.primary[a]) > options_.max_abs_value) {
      return Malformed(value_problem(fields[i], i, kind, options_.max_abs_value),
                       ReadReport::Status::kMalformed);
    }
  }
  if (layout.leading_counter && !CheckLeadingCounter(fields, decimal_comma)) return false;
  std::string problem;
  if (!ParseTime(fields, decimal_comma, &row.time_s, &problem)) {
    return Malformed(std::move(problem), ReadReport::Status::kMalformed);
  }
  row.accel = SecondaryValues(fields, layout.accel, decimal_comma, &accel_problems_);
  row.gyro = SecondaryValues(fields, layout.gyro, decimal_comma, &gyro_problems_);
  if (merge_ != nullptr && !merge_->At(row.time_s, &row.accel, &row.gyro)) {
    return Fail(merge_->status(), merge_->message());
  }
  if (std::isfinite(row.time_s)) {
    if (!first_time_) first_time_ = row.time_s;
    last_time_ = row.time_s;
    last_time_line_ = line_number_;
  }
  ++report_.samples_read;
  return Emit(row);
}

// The three values of `columns` in `fields`, NaN where a field is missing, not a finite
// number or beyond max_abs_value, each counted in *problems: a secondary sensor never
// costs the primary its sample, and the message says which values it lost.
Eigen::Vector3d Reader::SecondaryValues(
    const std::vector<std::string_view>& fields,
    const std::optional<std::array<std::size_t, 3>>& columns, bool decimal_comma,
    SecondaryProblems* problems) const {
  constexpr std::size_t kKept = 3;
  Eigen::Vector3d values = Eigen::Vector3d::Constant(kNaN);
  if (!columns) return values;
  for (int a = 0; a < 3; ++a) {
    const std::size_t i = (*columns)[a];
    double v = 0.0;
    std::string reason;
    if (i >= fields.size()) {
      reason = "no field " + std::to_string(i + 1);
    } else {
      const NumberKind kind = parse_number(fields[i], decimal_comma, &v);
      if (kind == NumberKind::kFinite && std::abs(v) <= options_.max_abs_value) {
        values[a] = v;
        continue;
      }
      reason = value_problem(fields[i], i, kind, options_.max_abs_value);
    }
    if (problems->first.size() < kKept) {
      problems->first.push_back(LineError{line_number_, std::move(reason)});
    }
    ++problems->count;
  }
  return values;
}

bool Reader::Emit(const Row& row) {
  if (sink_ != nullptr) {
    ++streamed_;
    if ((*sink_)(row)) return true;
    return Fail(ReadReport::Status::kIoError,
                "reading stopped by the caller at line " + std::to_string(line_number_));
  }
  Eigen::Vector3d extra[2];
  int count = 0;
  if (has_accel()) extra[count++] = row.accel;
  if (has_gyro()) extra[count++] = row.gyro;
  subsampler_.Add(row.primary, row.line, row.time_s, extra);
  return true;
}

bool Reader::has_accel() const {
  return layout_ &&
         (layout_->accel || (merge_ != nullptr && role_ == Role::kMagnetometer));
}

bool Reader::has_gyro() const {
  return layout_ && (layout_->gyro || (merge_ != nullptr && merge_->has_gyro()));
}

bool Reader::HandleLine(std::string_view line, bool overlong) {
  if (overlong) {
    if (!layout_) ++data_lines_;
    return Malformed("line longer than " + std::to_string(options_.max_line_bytes) +
                         " bytes (max_line_bytes)",
                     ReadReport::Status::kLimit);
  }
  if (line_number_ == 1 && line.substr(0, 3) == "\xEF\xBB\xBF") line.remove_prefix(3);
  // '#' starts a comment anywhere: no number or column name contains it.
  const std::size_t hash = line.find('#');
  if (hash != std::string_view::npos) line = line.substr(0, hash);
  line = trim(line);
  if (line.empty()) {
    ++comment_lines_;
    return true;
  }
  const char separator = layout_ ? layout_->separator : detect_separator(line);
  if (!split_fields(line, separator, options_.max_columns, &fields_)) {
    // Counted as a data line even before the layout: a file of nothing but such lines
    // must say why, not "only blank lines and comments".
    ++data_lines_;
    return Malformed(
        "more than " + std::to_string(options_.max_columns) + " fields (max_columns)",
        ReadReport::Status::kLimit);
  }
  if (layout_) {
    if (units_row_next_) {
      units_row_next_ = false;
      if (TryUnitsRow(fields_)) return true;
    }
    return ParseData(fields_, line);
  }
  return HandleFirstLines(line, separator);
}

bool Reader::HandleFirstLines(std::string_view line, char separator) {
  // No layout yet: a header, a preamble line, or the first data line.
  bool any_text = false;
  for (std::string_view f : fields_) {
    double v;
    if (parse_number(f, separator == ';', &v) == NumberKind::kNotANumber) any_text = true;
  }
  if (any_text) {
    switch (TryHeader(fields_, line)) {
      case HeaderResult::kHeader:
        return true;
      case HeaderResult::kStop:
        return false;
      case HeaderResult::kNotHeader:
        break;
    }
    ++text_lines_;
    candidate_header_ =
        std::string(line.substr(0, std::min<std::size_t>(line.size(), 200)));
    candidate_header_line_ = line_number_;
    candidate_names_.assign(fields_.begin(), fields_.end());
    return true;
  }
  if (!StartWithoutHeader(fields_.size(), separator)) return false;
  if (!layout_) {
    ++data_lines_;
    return Malformed(std::to_string(fields_.size()) +
                         (fields_.size() == 1 ? " field" : " fields") +
                         ", expected at least 3 numeric",
                     ReadReport::Status::kMalformed);
  }
  report_.layout = DescribeLayout();
  return ParseData(fields_, line);
}

void Reader::Begin(std::istream& input) {
  input_ = &input;
  lines_ = std::make_unique<LineReader>(input, options_.max_line_bytes);
}

bool Reader::Step() {
  if (done_) return false;
  std::string_view line;
  bool overlong = false;
  if (!lines_->Next(&line, &overlong)) {
    done_ = true;
    if (input_->bad()) {
      return Fail(ReadReport::Status::kIoError,
                  "read error after line " + std::to_string(line_number_));
    }
    Finish();
    return false;
  }
  line_number_ = lines_->line_number();
  ++report_.lines_total;
  if (line_number_ == 1 && starts_utf16(line)) {
    done_ = true;
    return Fail(ReadReport::Status::kNoSamples,
                "the input is UTF-16 encoded (byte-order mark at the start): save it as "
                "UTF-8 or ASCII");
  }
  if (!HandleLine(line, overlong)) {
    done_ = true;
    return false;
  }
  return true;
}

void Reader::Run(std::istream& input) {
  Begin(input);
  while (Step()) {
  }
}

void Reader::FinishSamples() {
  const std::int64_t held = subsampler_.size();
  auto take = [held](std::vector<double> values, Eigen::Matrix3Xd* out) {
    *out = Eigen::Map<const Eigen::Matrix3Xd>(values.data(), 3, held);
  };  // `values` is freed on return, before the next array is copied
  take(subsampler_.TakeXyz(), &samples_.raw);
  samples_.line_numbers = subsampler_.TakeLines();
  std::vector<double> times = subsampler_.TakeTimes();
  samples_.time_s.clear();
  if (layout_ && layout_->time && all_times_) samples_.time_s = std::move(times);
  samples_.accel.resize(3, 0);
  samples_.gyro.resize(3, 0);
  int k = 0;
  if (has_accel()) take(subsampler_.TakeExtra(k++), &samples_.accel);
  if (has_gyro()) take(subsampler_.TakeExtra(k++), &samples_.gyro);
}

void Reader::Finish() {
  subsampler_.Finish();
  const std::int64_t n = sink_ != nullptr ? streamed_ : subsampler_.size();
  report_.samples_kept = n;
  report_.subsampled = subsampler_.reduced();
  report_.subsample_cells = subsampler_.cells();
  FinishSamples();

  const std::string skipped =
      report_.lines_skipped == 0
          ? std::string()
          : std::to_string(report_.lines_skipped) + " malformed line" +
                (report_.lines_skipped == 1 ? "" : "s") + " (" +
                join_errors(report_.errors, report_.lines_skipped) + ")";
  if (n == 0) {
    ExplainNoSamples(skipped);
    return;
  }
  if (merge_ != nullptr && !FinishMerge()) return;
  if (!CheckNotGravity()) return;
  report_.status = ReadReport::Status::kOk;
  report_.message = FinishMessage(skipped);
}

bool Reader::FinishMerge() {
  merge_->Finish();
  if (!merge_->ok()) return Fail(merge_->status(), merge_->message());
  const AccelFileReport merged = merge_->report();
  if (merged.matched == 0) {
    char text[160];
    std::snprintf(text, sizeof text,
                  "no magnetometer time falls within the accelerometer file's (%.6g to "
                  "%.6g s; the magnetometer's run from %.6g to %.6g s)",
                  merged.first_time_s, merged.last_time_s, first_time_.value_or(kNaN),
                  last_time_.value_or(kNaN));
    return Fail(ReadReport::Status::kBadColumns,
                "accelerometer file '" + merged.path + "': " + text +
                    ": are both logs' times on one clock?");
  }
  const std::int64_t unmatched =
      merged.before_start + merged.after_end + merged.in_gaps + merged.without_time;
  if (unmatched > 0) {
    std::string why;
    auto add = [&why](std::int64_t count, const std::string& what) {
      if (count == 0) return;
      why += (why.empty() ? "" : ", ") + std::to_string(count) + " " + what;
    };
    char gap[64];
    std::snprintf(gap, sizeof gap, "in its gaps longer than %g periods",
                  options_.accel_max_gap_periods);
    add(merged.before_start, "before its first time");
    add(merged.after_end, "after its last");
    add(merged.in_gaps, gap);
    add(merged.without_time, "without a usable time of their own");
    notes_.push_back("no accelerometer value (NaN) for " + std::to_string(unmatched) +
                     " of " + std::to_string(report_.samples_read) +
                     " magnetometer samples: " + why);
  }
  if (!merge_->file_message().empty()) {
    notes_.push_back("accelerometer file: " + merge_->file_message());
  }
  return true;
}

std::string Reader::FinishMessage(const std::string& skipped) const {
  std::vector<std::string> parts;
  if (!skipped.empty()) parts.push_back("skipped " + skipped);
  if (report_.subsampled) {
    parts.push_back("kept " + std::to_string(report_.samples_kept) + " of " +
                    std::to_string(report_.samples_read) + " samples, spread over " +
                    std::to_string(report_.subsample_cells) +
                    " direction cells to preserve coverage (max_samples)");
  }
  if (layout_ && layout_->time && !all_times_ && role_ == Role::kMagnetometer) {
    parts.push_back("time column dropped: some samples have no numeric time");
  }
  for (const auto& [problems, sensor] : {std::pair{&accel_problems_, "accelerometer"},
                                         std::pair{&gyro_problems_, "gyroscope"}}) {
    if (problems->count == 0) continue;
    parts.push_back(std::to_string(problems->count) + " " + sensor +
                    (problems->count == 1 ? " value" : " values") +
                    " not usable, left out of those samples (" +
                    join_errors(problems->first, problems->count) + ")");
  }
  parts.insert(parts.end(), notes_.begin(), notes_.end());
  std::string message;
  for (const std::string& part : parts) message += (message.empty() ? "" : "; ") + part;
  return message;
}

void Reader::ExplainNoSamples(const std::string& skipped) {
  report_.status = ReadReport::Status::kNoSamples;
  if (report_.lines_total == 0) {
    report_.message = "the input is empty";
  } else if (data_lines_ == 0 && report_.header_line_number > 0 && layout_) {
    report_.message = "no data after the header on line " +
                      std::to_string(report_.header_line_number) + " ('" +
                      excerpt(report_.header_line) + "')";
  } else if (data_lines_ == 0 && text_lines_ == 0) {
    report_.message = "no data: only blank lines and comments";
  } else if (data_lines_ == 0) {
    if (!request_.primary_choice.names.empty()) {
      report_.status = ReadReport::Status::kBadColumns;
      report_.message = NamedColumns() + " not found in any header line";
    } else if (role_ == Role::kAccelFile) {
      report_.status = ReadReport::Status::kBadColumns;
      report_.message = NoAccelHeader();
    } else {
      report_.message =
          "no usable sample: no line has 3 numeric fields (last text line " +
          std::to_string(candidate_header_line_) + ": '" + excerpt(candidate_header_) +
          "')";
    }
  } else {
    report_.message = "no usable sample: " + skipped;
  }
}

}  // namespace magcal::internal
