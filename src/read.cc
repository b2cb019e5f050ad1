// Sample readers. The input is read line by line through a fixed 64 KiB buffer, so memory
// grows with the samples kept (Samples::raw, line numbers, times), never with the size
// of the file or of one line (a line beyond max_line_bytes is discarded as it streams).
#include "magcal/read.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <new>
#include <optional>
#include <stdexcept>
#include <string_view>
#include <system_error>

#include "algebraic_fit.h"
#include "magcal/coverage.h"
#include "magcal/fit.h"
#include "read_internal.h"

namespace magcal {
namespace internal {

// ---------------------------------------------------------------- LineReader

LineReader::LineReader(std::istream& input, std::size_t max_line_bytes)
    : input_(input), max_line_bytes_(max_line_bytes), buffer_(kBufferBytes) {}

bool LineReader::Refill() {
  if (eof_) return false;
  const std::streamsize n =
      input_.rdbuf() == nullptr
          ? 0
          : input_.rdbuf()->sgetn(buffer_.data(),
                                  static_cast<std::streamsize>(buffer_.size()));
  begin_ = 0;
  end_ = n > 0 ? static_cast<std::size_t>(n) : 0;
  if (end_ == 0) eof_ = true;
  return end_ > 0;
}

bool LineReader::Next(std::string_view* line, bool* overlong) {
  line_.clear();
  *overlong = false;
  bool got_any = false;
  for (;;) {
    if (begin_ == end_ && !Refill()) {
      if (!got_any) return false;
      break;
    }
    // The '\n' of a CRLF pair split across two reads belongs to the previous line.
    if (pending_cr_) {
      pending_cr_ = false;
      if (buffer_[begin_] == '\n') {
        ++begin_;
        continue;
      }
    }
    got_any = true;
    const char* start = buffer_.data() + begin_;
    const char* stop = buffer_.data() + end_;
    const char* terminator =
        std::find_if(start, stop, [](char c) { return c == '\n' || c == '\r'; });
    const std::size_t chunk = static_cast<std::size_t>(terminator - start);
    if (!*overlong) {
      if (line_.size() + chunk > max_line_bytes_) {
        *overlong = true;
        line_.clear();
        line_.shrink_to_fit();
      } else {
        line_.append(start, chunk);
      }
    }
    begin_ += chunk;
    if (terminator != stop) {
      ++begin_;
      if (*terminator == '\r') pending_cr_ = true;
      break;
    }
  }
  ++line_number_;
  *line = line_;
  return true;
}

// ---------------------------------------------------------------- fields

namespace {

bool is_blank(char c) { return c == ' ' || c == '\t' || c == '\v' || c == '\f'; }

std::string_view trim(std::string_view text) {
  while (!text.empty() && is_blank(text.front())) text.remove_prefix(1);
  while (!text.empty() && is_blank(text.back())) text.remove_suffix(1);
  return text;
}

std::string_view strip_quotes(std::string_view text) {
  if (text.size() >= 2 && ((text.front() == '"' && text.back() == '"') ||
                           (text.front() == '\'' && text.back() == '\''))) {
    text = trim(text.substr(1, text.size() - 2));
  }
  return text;
}

std::string lower(std::string_view text) {
  std::string out(text);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

// Printable excerpt of a field for a message: at most 20 bytes, control and non-ASCII
// bytes as '?', so binary garbage cannot mangle a terminal.
std::string excerpt(std::string_view text) {
  constexpr std::size_t kMax = 20;
  std::string out;
  for (std::size_t i = 0; i < text.size() && i < kMax; ++i) {
    const unsigned char c = static_cast<unsigned char>(text[i]);
    out += (c >= 0x20 && c < 0x7f) ? static_cast<char>(c) : '?';
  }
  if (text.size() > kMax) out += "...";
  return out;
}

// A 1-based column index such as "7".
bool is_index(std::string_view text) {
  text = trim(text);
  return !text.empty() && std::all_of(text.begin(), text.end(), [](char c) {
    return std::isdigit(static_cast<unsigned char>(c)) != 0;
  });
}

}  // namespace

char detect_separator(std::string_view line) {
  if (line.find(';') != std::string_view::npos) return ';';
  if (line.find('\t') != std::string_view::npos) return '\t';
  if (line.find(',') != std::string_view::npos) return ',';
  return ' ';
}

const char* separator_name(char separator) {
  switch (separator) {
    case ';':
      return "semicolon separated";
    case '\t':
      return "tab separated";
    case ',':
      return "comma separated";
    default:
      return "whitespace separated";
  }
}

bool split_fields(std::string_view line, char separator, std::size_t max_fields,
                  std::vector<std::string_view>* fields) {
  fields->clear();
  if (separator == ' ') {
    std::size_t i = 0;
    while (i < line.size()) {
      while (i < line.size() && is_blank(line[i])) ++i;
      if (i == line.size()) break;
      const std::size_t start = i;
      while (i < line.size() && !is_blank(line[i])) ++i;
      if (fields->size() == max_fields) return false;
      fields->push_back(strip_quotes(line.substr(start, i - start)));
    }
    return true;
  }
  std::size_t start = 0;
  for (;;) {
    const std::size_t stop = line.find(separator, start);
    if (fields->size() == max_fields) return false;
    const std::string_view field = line.substr(
        start, stop == std::string_view::npos ? std::string_view::npos : stop - start);
    fields->push_back(strip_quotes(trim(field)));
    if (stop == std::string_view::npos) break;
    start = stop + 1;
  }
  // "1,2,3," has an empty last field: a trailing separator, not a missing value.
  if (fields->size() > 1 && fields->back().empty()) fields->pop_back();
  return true;
}

NumberKind parse_number(std::string_view field, bool decimal_comma, double* value) {
  field = trim(field);
  if (!field.empty() && field.front() == '+') field.remove_prefix(1);
  if (field.empty()) return NumberKind::kNotANumber;
  std::string replaced;
  if (decimal_comma && field.find(',') != std::string_view::npos) {
    replaced.assign(field);
    std::replace(replaced.begin(), replaced.end(), ',', '.');
    field = replaced;
  }
  const char* first = field.data();
  const char* last = field.data() + field.size();
  const auto result = std::from_chars(first, last, *value, std::chars_format::general);
  if (result.ec == std::errc::result_out_of_range) {
    // Overflow ("1e400") or underflow ("1e-400"): from_chars leaves value unchanged.
    if (result.ptr != last) return NumberKind::kNotANumber;
    const bool tiny =
        field.find_first_of("eE") != std::string_view::npos &&
        field.find('-', field.find_first_of("eE")) != std::string_view::npos;
    if (tiny) {
      *value = 0.0;
      return NumberKind::kFinite;
    }
    return NumberKind::kOutOfRange;
  }
  if (result.ec != std::errc() || result.ptr != last) return NumberKind::kNotANumber;
  if (!std::isfinite(*value)) return NumberKind::kNonFinite;
  return NumberKind::kFinite;
}

// ---------------------------------------------------------------- header names

namespace {

// Canonical unit for a lower-case unit token, or nullptr.
const char* canonical_unit(std::string_view token) {
  static const struct {
    const char* token;
    const char* unit;
  } kUnits[] = {
      {"ut", "uT"},         {"\xc2\xb5t", "uT"},  {"\xce\xbct", "uT"},  // micro sign, mu
      {"microtesla", "uT"}, {"nt", "nT"},         {"nanotesla", "nT"}, {"mt", "mT"},
      {"mg", "mG"},         {"milligauss", "mG"}, {"gauss", "gauss"},  {"ga", "gauss"},
      {"g", "gauss"},       {"counts", "counts"}, {"count", "counts"}, {"lsb", "counts"},
      {"raw", "counts"},    {"adc", "counts"},
  };
  for (const auto& entry : kUnits) {
    if (token == entry.token) return entry.unit;
  }
  return nullptr;
}

bool is_name_separator(char c) {
  return c == '_' || c == ' ' || c == '-' || c == '.' || c == ':' || c == '/';
}

// Splits "mag_x_uT", "MagX (uT)", "mx[counts]" into a lower-case compact stem
// ("magx", "mx") and a canonical unit ("uT", "" when none).
void split_name(std::string_view name, std::string* stem, std::string* unit) {
  std::string text = lower(trim(name));
  unit->clear();
  // "(uT)" or "[uT]" at the end.
  if (!text.empty() && (text.back() == ')' || text.back() == ']')) {
    const char open = text.back() == ')' ? '(' : '[';
    const std::size_t at = text.rfind(open);
    if (at != std::string::npos) {
      const std::string inner(
          trim(std::string_view(text).substr(at + 1, text.size() - at - 2)));
      if (const char* u = canonical_unit(inner)) *unit = u;
      text.erase(at);
    }
  }
  // "_uT" suffix after a separator.
  if (unit->empty()) {
    const std::size_t at = text.find_last_of("_ -./:");
    if (at != std::string::npos && at + 1 < text.size()) {
      if (const char* u = canonical_unit(std::string_view(text).substr(at + 1))) {
        *unit = u;
        text.erase(at);
      }
    }
  }
  stem->clear();
  for (char c : text) {
    if (!is_name_separator(c)) *stem += c;
  }
}

// Axis 0, 1, 2 for a magnetometer column name, or -1.
int magnetometer_axis(std::string_view name, std::string* unit) {
  std::string stem;
  split_name(name, &stem, unit);
  if (stem.size() < 2) return -1;
  const char axis = stem.back();
  if (axis != 'x' && axis != 'y' && axis != 'z') return -1;
  const std::string_view prefix = std::string_view(stem).substr(0, stem.size() - 1);
  auto ends_with = [prefix](std::string_view suffix) {
    return prefix.size() >= suffix.size() &&
           prefix.substr(prefix.size() - suffix.size()) == suffix;
  };
  const bool known = prefix == "m" || ends_with("mag") || ends_with("magnetometer") ||
                     ends_with("magnetic") || ends_with("magneticfield") ||
                     ends_with("compass") || ends_with("magn");
  return known ? axis - 'x' : -1;
}

// Seconds per unit for a time column name ("t", "time_ms", "timestamp (us)"), or 0.
double time_scale(std::string_view name) {
  std::string text = lower(trim(name));
  for (char& c : text) {
    if (c == '(' || c == ')' || c == '[' || c == ']' || is_name_separator(c)) c = ' ';
  }
  std::vector<std::string_view> words;
  split_fields(text, ' ', 8, &words);
  if (words.empty() || words.size() > 2) return 0.0;
  const std::string_view base = words[0];
  if (base != "t" && base != "time" && base != "timestamp" && base != "seconds")
    return 0.0;
  if (words.size() == 1) return 1.0;
  const std::string_view unit = words[1];
  if (unit == "s" || unit == "sec") return 1.0;
  if (unit == "ms") return 1e-3;
  if (unit == "us" || unit == "\xc2\xb5s") return 1e-6;
  if (unit == "ns") return 1e-9;
  return 0.0;
}

}  // namespace

// ---------------------------------------------------------------- subsampling

Subsampler::Subsampler(std::int64_t max_samples) : max_samples_(max_samples) {}

void Subsampler::Add(const Eigen::Vector3d& raw, std::int64_t line, double time) {
  for (int i = 0; i < 3; ++i) xyz_.push_back(raw[i]);
  lines_.push_back(line);
  times_.push_back(time);
  // size() / 2 >= max rather than size() >= 2 * max: no overflow for any max.
  if (max_samples_ > 0 && size() / 2 >= max_samples_) Reduce();
}

void Subsampler::Finish() {
  if (max_samples_ > 0 && size() > max_samples_) Reduce();
}

namespace {

// Water-filling over groups of candidate samples (each in time order): the largest
// per-group quota q with sum min(count, q) <= budget, then the remainder one each to
// the groups still holding more, in order. Sparse groups keep every sample; within a
// group the kept ones are evenly spaced in time. Appends to *kept.
void water_fill(const std::vector<std::vector<std::int64_t>>& groups, std::int64_t budget,
                std::vector<std::int64_t>* kept) {
  if (budget <= 0) return;
  std::int64_t total = 0;
  for (const auto& g : groups) total += static_cast<std::int64_t>(g.size());
  auto taken = [&groups](std::int64_t q) {
    std::int64_t sum = 0;
    for (const auto& g : groups) sum += std::min(static_cast<std::int64_t>(g.size()), q);
    return sum;
  };
  std::int64_t lo = 0, hi = total;
  while (lo < hi) {
    const std::int64_t mid = lo + (hi - lo + 1) / 2;
    if (taken(mid) <= budget) {
      lo = mid;
    } else {
      hi = mid - 1;
    }
  }
  std::int64_t remaining = budget - taken(lo);
  for (const auto& g : groups) {
    const std::int64_t count = static_cast<std::int64_t>(g.size());
    std::int64_t quota = std::min(count, lo);
    if (remaining > 0 && count > quota) {
      ++quota;
      --remaining;
    }
    for (std::int64_t j = 0; j < quota; ++j) kept->push_back(g[j * count / quota]);
  }
}

// Groups sample indices by cell (key), each group in index (time) order; indices with
// key < 0 are left out.
std::vector<std::vector<std::int64_t>> group_by(const std::vector<int>& key) {
  const std::int64_t n = static_cast<std::int64_t>(key.size());
  std::vector<std::int64_t> order;
  order.reserve(key.size());
  for (std::int64_t i = 0; i < n; ++i) {
    if (key[i] >= 0) order.push_back(i);
  }
  std::stable_sort(order.begin(), order.end(),
                   [&key](std::int64_t a, std::int64_t b) { return key[a] < key[b]; });
  std::vector<std::vector<std::int64_t>> groups;
  for (std::size_t k = 0; k < order.size(); ++k) {
    if (k == 0 || key[order[k]] != key[order[k - 1]]) groups.emplace_back();
    groups.back().push_back(order[k]);
  }
  return groups;
}

}  // namespace

void Subsampler::Reduce() {
  const std::int64_t n = size();
  const std::int64_t keep = max_samples_;
  const Eigen::Map<const Eigen::Matrix3Xd> raw(xyz_.data(), 3, n);
  // The frame the fit will judge coverage in, approximately: an algebraic ellipsoid fit
  // of the held samples, directions shape^-1 (m - centre) (within a few tenths of a
  // degree of the refined fit's calibrated directions on real logs). When that fit
  // fails (too few, degenerate, not an ellipsoid), directions about a robust centre:
  // midpoint of the 1st and 99th percentiles per axis, so a few glitch rows cannot drag
  // it.
  Eigen::Vector3d centre;
  Eigen::Matrix3d unwarp = Eigen::Matrix3d::Identity();
  const AlgebraicFit ellipsoid = algebraic_fit(raw, Model::kSymmetric);
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> shape(ellipsoid.shape);
  // Axis ratio below 10: any magnetometer's soft iron is within a few tens of percent.
  if (ellipsoid.status == FitStatus::kOk && ellipsoid.centre.allFinite() &&
      shape.eigenvalues()(0) > 0.1 * shape.eigenvalues()(2)) {
    centre = ellipsoid.centre;
    unwarp = shape.eigenvectors() * shape.eigenvalues().cwiseInverse().asDiagonal() *
             shape.eigenvectors().transpose();
  } else {
    std::vector<double> axis_values(static_cast<std::size_t>(n));
    for (int a = 0; a < 3; ++a) {
      for (std::int64_t i = 0; i < n; ++i) axis_values[i] = xyz_[3 * i + a];
      const std::size_t lo = static_cast<std::size_t>(0.01 * (n - 1));
      const std::size_t hi = static_cast<std::size_t>(0.99 * (n - 1));
      std::nth_element(axis_values.begin(), axis_values.begin() + lo, axis_values.end());
      const double low = axis_values[lo];
      std::nth_element(axis_values.begin(), axis_values.begin() + hi, axis_values.end());
      centre[a] = 0.5 * (low + axis_values[hi]);
    }
  }
  Eigen::Matrix3Xd directions = unwarp * (raw.colwise() - centre);
  // A sample at the centre itself has no direction: it is only kept by the last step.
  auto cells_of = [&directions](int cells) {
    std::vector<int> key(static_cast<std::size_t>(directions.cols()), -1);
    for (Eigen::Index i = 0; i < directions.cols(); ++i) {
      const double norm = directions.col(i).norm();
      if (norm > 0.0 && std::isfinite(norm))
        key[i] = coverage_cell(directions.col(i), cells);
    }
    return key;
  };
  std::vector<std::int64_t> kept;
  kept.reserve(static_cast<std::size_t>(std::min(keep, n)));
  // 1. One sample in each of the fit's coverage cells (CoverageOptions().cells of them,
  // coverage_cell()): the one nearest the cell's centre, about 10 degrees from its edges,
  // so a small difference between this frame and the fit's cannot move it out. With
  // fewer samples to keep than covered cells, the fullest cells get one.
  const int coverage_cells = CoverageOptions().cells;
  {
    std::vector<int> key = cells_of(coverage_cells);
    std::vector<std::pair<std::int64_t, std::int64_t>> chosen;  // (-count, sample)
    for (const auto& group : group_by(key)) {
      const Eigen::Vector3d middle = coverage_cell_centre(key[group[0]], coverage_cells);
      std::int64_t best = group[0];
      double best_cos = -2.0;
      for (std::int64_t i : group) {
        const double cos = middle.dot(directions.col(i).normalized());
        if (cos > best_cos) {
          best_cos = cos;
          best = i;
        }
      }
      chosen.emplace_back(-static_cast<std::int64_t>(group.size()), best);
    }
    if (static_cast<std::int64_t>(chosen.size()) > keep) {
      std::stable_sort(chosen.begin(), chosen.end(),
                       [](const auto& a, const auto& b) { return a.first < b.first; });
      chosen.resize(static_cast<std::size_t>(keep));
    }
    for (const auto& c : chosen) kept.push_back(c.second);
  }
  // 2. The rest spread evenly over a finer grid, about 8 samples per cell at the target
  // size (coverage_cells to kMaxFineCells cells), the rest evenly in time.
  constexpr std::int64_t kMaxFineCells = 3200;
  const int fine_cells =
      static_cast<int>(std::clamp<std::int64_t>(keep / 8, coverage_cells, kMaxFineCells));
  cells_ = fine_cells;
  {
    std::vector<int> key = cells_of(fine_cells);
    for (std::int64_t i : kept) key[i] = -1;
    water_fill(group_by(key), keep - static_cast<std::int64_t>(kept.size()), &kept);
  }
  // 3. Samples without a direction, if the budget still allows.
  if (static_cast<std::int64_t>(kept.size()) < keep) {
    std::vector<int> key(static_cast<std::size_t>(n), -1);
    for (Eigen::Index i = 0; i < n; ++i) {
      const double norm = directions.col(i).norm();
      if (!(norm > 0.0 && std::isfinite(norm))) key[i] = 0;
    }
    water_fill(group_by(key), keep - static_cast<std::int64_t>(kept.size()), &kept);
  }
  std::sort(kept.begin(), kept.end());
  std::vector<double> xyz;
  std::vector<std::int64_t> lines;
  std::vector<double> times;
  xyz.reserve(3 * kept.size());
  lines.reserve(kept.size());
  times.reserve(kept.size());
  for (std::int64_t i : kept) {
    for (int a = 0; a < 3; ++a) xyz.push_back(xyz_[3 * i + a]);
    lines.push_back(lines_[i]);
    times.push_back(times_[i]);
  }
  xyz_.swap(xyz);
  lines_.swap(lines);
  times_.swap(times);
  reduced_ = true;
}

// ---------------------------------------------------------------- the reader

namespace {

struct Layout {
  char separator = ',';
  std::array<std::size_t, 3> mag{0, 1, 2};  // 0-based field indices
  std::optional<std::size_t> time;
  double time_scale = 1.0;
  std::size_t min_fields = 3;
  // No header and 4 columns: field 1 is taken for a timestamp or counter only while it
  // never decreases (checked on every line).
  bool leading_counter = false;
};

class Reader {
 public:
  Reader(const ReadOptions& options, ReadReport* report, Samples* samples,
         const SampleSink* sink = nullptr)
      : options_(options),
        report_(*report),
        samples_(*samples),
        subsampler_(sink != nullptr ? 0 : options.max_samples),
        sink_(sink) {
    // Validate() guarantees three indices or three names when columns is set.
    if (!options.columns.empty() && is_index(options.columns[0])) {
      std::array<std::size_t, 3> idx{};
      for (int a = 0; a < 3; ++a) {
        idx[a] =
            static_cast<std::size_t>(std::stoull(std::string(trim(options.columns[a])))) -
            1;
      }
      user_indices_ = idx;
    }
  }

  void Run(std::istream& input);

 private:
  // Returns false when reading must stop (report_ status set).
  bool HandleLine(std::string_view line, bool overlong);
  bool TryHeader(const std::vector<std::string_view>& fields, std::string_view line);
  bool StartWithoutHeader(std::size_t field_count, char separator);
  bool Malformed(std::string reason, ReadReport::Status strict_status);
  bool ParseData(const std::vector<std::string_view>& fields, std::string_view line);
  void Finish();
  std::string DescribeLayout() const;

  const ReadOptions& options_;
  ReadReport& report_;
  Samples& samples_;
  Subsampler subsampler_;
  std::int64_t line_number_ = 0;
  std::optional<Layout> layout_;
  std::vector<std::string_view> fields_;
  // The last text line seen before any data: a header whose names we did not recognise.
  std::string candidate_header_;
  std::int64_t candidate_header_line_ = 0;
  std::vector<std::string> candidate_names_;
  std::array<std::string, 3> header_units_;
  std::int64_t data_lines_ = 0;     // lines that were meant as data
  std::int64_t comment_lines_ = 0;  // blank or '#'
  std::int64_t text_lines_ = 0;     // non-numeric lines before the layout
  bool all_times_ = true;
  // Layout::leading_counter: the last value of field 1 and its line.
  std::optional<double> last_leading_;
  std::int64_t last_leading_line_ = 0;
  std::optional<std::array<std::size_t, 3>> user_indices_;
  const SampleSink* sink_ = nullptr;  // streaming: samples go here, not to subsampler_
  std::int64_t streamed_ = 0;
};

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

std::string Reader::DescribeLayout() const {
  std::string text = separator_name(layout_->separator);
  if (report_.header_line_number > 0) {
    text += "; header on line " + std::to_string(report_.header_line_number);
  } else {
    text += "; no header";
  }
  text += "; columns " + samples_.column_names[0] + "," + samples_.column_names[1] + "," +
          samples_.column_names[2] + " (" + std::to_string(layout_->mag[0] + 1) + "," +
          std::to_string(layout_->mag[1] + 1) + "," +
          std::to_string(layout_->mag[2] + 1) + ")";
  if (layout_->time) text += "; time column " + std::to_string(*layout_->time + 1);
  if (!samples_.units.empty()) text += "; units " + samples_.units;
  return text;
}

bool Reader::TryHeader(const std::vector<std::string_view>& fields,
                       std::string_view line) {
  std::array<std::optional<std::size_t>, 3> found;
  if (!options_.columns.empty() && !user_indices_) {
    for (int a = 0; a < 3; ++a) {
      const std::string want = lower(trim(options_.columns[a]));
      for (std::size_t i = 0; i < fields.size(); ++i) {
        if (lower(fields[i]) == want) {
          found[a] = i;
          break;
        }
      }
    }
  } else if (user_indices_) {
    // Indices given: a text line wide enough is the header that names them.
    const auto& idx = *user_indices_;
    if (std::max({idx[0], idx[1], idx[2]}) >= fields.size()) return false;
    for (int a = 0; a < 3; ++a) found[a] = idx[a];
  } else {
    for (std::size_t i = 0; i < fields.size(); ++i) {
      std::string unit;
      const int axis = magnetometer_axis(fields[i], &unit);
      if (axis >= 0 && !found[axis]) {
        found[axis] = i;
        header_units_[axis] = unit;
      }
    }
  }
  if (!found[0] || !found[1] || !found[2]) return false;
  if (*found[0] == *found[1] || *found[1] == *found[2] || *found[0] == *found[2]) {
    return false;
  }
  Layout layout;
  layout.separator = detect_separator(line);
  for (int a = 0; a < 3; ++a) {
    layout.mag[a] = *found[a];
    samples_.column_names[a] = std::string(fields[*found[a]]);
  }
  for (std::size_t i = 0; i < fields.size(); ++i) {
    const double scale = time_scale(fields[i]);
    if (scale > 0.0) {
      layout.time = i;
      layout.time_scale = scale;
      break;
    }
  }
  layout.min_fields = std::max({layout.mag[0], layout.mag[1], layout.mag[2]}) + 1;
  if (header_units_[0] == header_units_[1] && header_units_[1] == header_units_[2]) {
    samples_.units = header_units_[0];
  }
  report_.header_line =
      std::string(line.substr(0, std::min<std::size_t>(line.size(), 200)));
  report_.header_line_number = line_number_;
  layout_ = layout;
  report_.layout = DescribeLayout();
  return true;
}

bool Reader::StartWithoutHeader(std::size_t field_count, char separator) {
  if (!options_.columns.empty() && !user_indices_) {
    report_.status = ReadReport::Status::kBadColumns;
    report_.message =
        "columns " + options_.columns[0] + "," + options_.columns[1] + "," +
        options_.columns[2] + " not found: no header line names them" +
        (candidate_header_.empty() ? std::string(" (the file has no header)")
                                   : " (last text line before the data: line " +
                                         std::to_string(candidate_header_line_) + " '" +
                                         excerpt(candidate_header_) + "')");
    return false;
  }
  Layout layout;
  layout.separator = separator;
  if (user_indices_) {
    layout.mag = *user_indices_;
  } else if (field_count == 3) {
    layout.mag = {0, 1, 2};
  } else if (field_count == 4) {
    layout.mag = {1, 2, 3};         // a leading timestamp or sample counter...
    layout.leading_counter = true;  // ...as long as it never decreases
  } else if (field_count > 4) {
    report_.status = ReadReport::Status::kBadColumns;
    const std::string example = std::to_string(field_count - 2) + "," +
                                std::to_string(field_count - 1) + "," +
                                std::to_string(field_count);
    report_.message =
        (candidate_header_.empty()
             ? "line " + std::to_string(line_number_) + " has " +
                   std::to_string(field_count) +
                   " numeric columns and no header names the magnetometer axes"
             : "no magnetometer columns named in the header on line " +
                   std::to_string(candidate_header_line_) + " ('" +
                   excerpt(candidate_header_) + "'), and line " +
                   std::to_string(line_number_) + " has " + std::to_string(field_count) +
                   " numeric columns") +
        ": choose them with --columns (e.g. --columns " + example + ")";
    return false;
  } else {
    return true;  // too few fields: reported as malformed by the caller
  }
  layout.min_fields = std::max({layout.mag[0], layout.mag[1], layout.mag[2]}) + 1;
  // Names from an unrecognised header with the same width ("a,b,c" over 3 columns).
  // (With --columns indices the layout may reach past this line's fields: check each.)
  const bool names =
      candidate_names_.size() == field_count &&
      std::all_of(layout.mag.begin(), layout.mag.end(),
                  [this](std::size_t i) { return i < candidate_names_.size(); });
  for (int a = 0; a < 3; ++a) {
    samples_.column_names[a] = names ? candidate_names_[layout.mag[a]]
                                     : "column " + std::to_string(layout.mag[a] + 1);
  }
  if (names) {
    report_.header_line = candidate_header_;
    report_.header_line_number = candidate_header_line_;
  }
  layout_ = layout;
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
  Eigen::Vector3d raw;
  for (int a = 0; a < 3; ++a) {
    const std::size_t i = layout.mag[a];
    const std::string field_name = "field " + std::to_string(i + 1);
    switch (parse_number(fields[i], decimal_comma, &raw[a])) {
      case NumberKind::kFinite:
        break;
      case NumberKind::kNotANumber:
        return Malformed(field_name + " ('" + excerpt(fields[i]) + "') is not a number",
                         ReadReport::Status::kMalformed);
      case NumberKind::kNonFinite:
        return Malformed(
            "non-finite value in " + field_name + " ('" + excerpt(fields[i]) + "')",
            ReadReport::Status::kMalformed);
      case NumberKind::kOutOfRange:
        return Malformed(
            "value in " + field_name + " ('" + excerpt(fields[i]) + "') out of range",
            ReadReport::Status::kMalformed);
    }
    if (std::abs(raw[a]) > options_.max_abs_value) {
      char limit[32];
      std::snprintf(limit, sizeof limit, "%g", options_.max_abs_value);
      return Malformed("value in " + field_name + " ('" + excerpt(fields[i]) +
                           "') out of range (|value| > " + limit + ")",
                       ReadReport::Status::kMalformed);
    }
  }
  if (layout.leading_counter) {
    // A time or counter never decreases; x, y, z, temperature (say) does within a few
    // lines of a turning sensor. Fitting y, z, temperature would fail as "coplanar",
    // blaming the user: stop here and ask instead.
    double leading = 0.0;
    if (parse_number(fields[0], decimal_comma, &leading) == NumberKind::kFinite) {
      if (last_leading_ && leading < *last_leading_) {
        char previous[32];
        std::snprintf(previous, sizeof previous, "%.10g", *last_leading_);
        report_.status = ReadReport::Status::kBadColumns;
        report_.message =
            "line " + std::to_string(line_number_) + " has " +
            std::to_string(fields.size()) +
            " numeric columns and no header, and column 1 decreases there (from " +
            previous + " on line " + std::to_string(last_leading_line_) + " to " +
            excerpt(fields[0]) +
            "), so it is not a timestamp or counter: choose the magnetometer columns " +
            "with --columns (e.g. --columns 1,2,3 when the 4th is a temperature)";
        return false;
      }
      last_leading_ = leading;
      last_leading_line_ = line_number_;
    }
  }
  double time = 0.0;
  if (layout.time) {
    double t = 0.0;
    if (*layout.time < fields.size() &&
        parse_number(fields[*layout.time], decimal_comma, &t) == NumberKind::kFinite) {
      time = t * layout.time_scale;
    } else {
      all_times_ = false;
    }
  }
  ++report_.samples_read;
  if (sink_ != nullptr) {
    ++streamed_;
    if ((*sink_)(raw, line_number_, layout.time ? time : std::nan(""))) return true;
    report_.status = ReadReport::Status::kIoError;
    report_.message =
        "reading stopped by the caller at line " + std::to_string(line_number_);
    return false;
  }
  subsampler_.Add(raw, line_number_, time);
  return true;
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
  if (layout_) return ParseData(fields_, line);

  // No layout yet: a header, a preamble line, or the first data line.
  bool any_text = false;
  for (std::string_view f : fields_) {
    double v;
    if (parse_number(f, separator == ';', &v) == NumberKind::kNotANumber) any_text = true;
  }
  if (any_text) {
    if (TryHeader(fields_, line)) return true;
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

void Reader::Run(std::istream& input) {
  internal::LineReader lines(input, options_.max_line_bytes);
  std::string_view line;
  bool overlong = false;
  bool first = true;
  while (lines.Next(&line, &overlong)) {
    line_number_ = lines.line_number();
    ++report_.lines_total;
    if (first) {
      first = false;
      if (line.size() >= 2 && ((static_cast<unsigned char>(line[0]) == 0xFF &&
                                static_cast<unsigned char>(line[1]) == 0xFE) ||
                               (static_cast<unsigned char>(line[0]) == 0xFE &&
                                static_cast<unsigned char>(line[1]) == 0xFF))) {
        report_.status = ReadReport::Status::kNoSamples;
        report_.message =
            "the input is UTF-16 encoded (byte-order mark at the start): save it as "
            "UTF-8 "
            "or ASCII";
        return;
      }
    }
    if (!HandleLine(line, overlong)) return;
  }
  if (input.bad()) {
    report_.status = ReadReport::Status::kIoError;
    report_.message = "read error after line " + std::to_string(line_number_);
    return;
  }
  Finish();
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

void Reader::Finish() {
  subsampler_.Finish();
  const std::int64_t n = sink_ != nullptr ? streamed_ : subsampler_.size();
  report_.samples_kept = n;
  samples_.raw.resize(3, subsampler_.size());
  for (std::int64_t i = 0; i < subsampler_.size(); ++i) {
    for (int a = 0; a < 3; ++a) samples_.raw(a, i) = subsampler_.xyz()[3 * i + a];
  }
  samples_.line_numbers = subsampler_.lines();
  samples_.time_s.clear();
  if (layout_ && layout_->time && all_times_) samples_.time_s = subsampler_.times();
  report_.subsampled = subsampler_.reduced();
  report_.subsample_cells = subsampler_.cells();

  const std::string skipped =
      report_.lines_skipped == 0
          ? std::string()
          : std::to_string(report_.lines_skipped) + " malformed line" +
                (report_.lines_skipped == 1 ? "" : "s") + " (" +
                join_errors(report_.errors, report_.lines_skipped) + ")";
  if (n == 0) {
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
      if (!options_.columns.empty() && !user_indices_) {
        report_.status = ReadReport::Status::kBadColumns;
        report_.message = "columns " + options_.columns[0] + "," + options_.columns[1] +
                          "," + options_.columns[2] + " not found in any header line";
      } else {
        report_.message =
            "no usable sample: no line has 3 numeric fields (last text line " +
            std::to_string(candidate_header_line_) + ": '" + excerpt(candidate_header_) +
            "')";
      }
    } else {
      report_.message = "no usable sample: " + skipped;
    }
    return;
  }
  report_.status = ReadReport::Status::kOk;
  std::string message;
  if (!skipped.empty()) message = "skipped " + skipped;
  if (report_.subsampled) {
    if (!message.empty()) message += "; ";
    message += "kept " + std::to_string(n) + " of " +
               std::to_string(report_.samples_read) + " samples, spread over " +
               std::to_string(report_.subsample_cells) +
               " direction cells to preserve coverage (max_samples)";
  }
  if (layout_ && layout_->time && !all_times_) {
    if (!message.empty()) message += "; ";
    message += "time column dropped: some samples have no numeric time";
  }
  report_.message = message;
}

}  // namespace
}  // namespace internal

bool ReadOptions::Validate(std::string* error) const {
  auto fail = [error](std::string why) {
    if (error != nullptr) *error = std::move(why);
    return false;
  };
  if (!columns.empty()) {
    if (columns.size() != 3) {
      return fail("columns: expected 3 names or 3 1-based indices, got " +
                  std::to_string(columns.size()));
    }
    int numeric = 0;
    for (const std::string& c : columns) {
      const std::string_view text = internal::trim(c);
      if (text.empty()) return fail("columns: empty column name");
      unsigned long long value = 0;
      const auto r = std::from_chars(text.data(), text.data() + text.size(), value);
      if (r.ec == std::errc() && r.ptr == text.data() + text.size()) {
        if (value == 0 || value > max_columns) {
          return fail("columns: index " + std::string(text) + " out of range 1.." +
                      std::to_string(max_columns));
        }
        ++numeric;
      }
    }
    if (numeric != 0 && numeric != 3) {
      return fail("columns: give three names or three 1-based indices, not a mix");
    }
    if (numeric == 3) {
      std::vector<std::string> sorted(columns);
      for (auto& s : sorted)
        s = std::to_string(std::stoull(std::string(internal::trim(s))));
      std::sort(sorted.begin(), sorted.end());
      if (std::adjacent_find(sorted.begin(), sorted.end()) != sorted.end()) {
        return fail("columns: the three indices must differ");
      }
    } else {
      std::vector<std::string> names;
      for (const auto& c : columns) names.push_back(internal::lower(internal::trim(c)));
      std::sort(names.begin(), names.end());
      if (std::adjacent_find(names.begin(), names.end()) != names.end()) {
        return fail("columns: the three names must differ");
      }
    }
  }
  if (max_line_bytes == 0) return fail("max_line_bytes must be positive");
  if (max_columns < 3) return fail("max_columns must be at least 3");
  if (!(max_abs_value > 0.0)) return fail("max_abs_value must be positive");
  if (max_samples < 0) return fail("max_samples must be >= 0 (0 keeps all)");
  if (max_samples > 0 && max_samples < 10) {
    return fail("max_samples must be 0 (keep all) or at least 10");
  }
  if (max_samples > kMaxSamplesLimit) {
    return fail("max_samples must be at most " + std::to_string(kMaxSamplesLimit) +
                " (11 days of a 100 Hz log); use 0 to keep every sample");
  }
  if (max_reported_errors < 0) return fail("max_reported_errors must be >= 0");
  return true;
}

namespace internal {
namespace {

ReadReport read(std::istream& input, const ReadOptions& options, const SampleSink* sink,
                Samples* samples) {
  ReadReport report;
  *samples = Samples();
  samples->column_names = {"column 1", "column 2", "column 3"};
  std::string error;
  if (!options.Validate(&error)) {
    report.status = ReadReport::Status::kInvalidOptions;
    report.message = error;
    return report;
  }
  // Memory is bounded by the samples kept, but a machine can still run out of it: say
  // so rather than let std::bad_alloc cross the API.
  try {
    internal::Reader reader(options, &report, samples, sink);
    reader.Run(input);
  } catch (const std::exception& e) {
    // Only allocation failures are caught; anything else (the sink's own) is the
    // caller's.
    if (dynamic_cast<const std::bad_alloc*>(&e) == nullptr &&
        dynamic_cast<const std::length_error*>(&e) == nullptr) {
      throw;
    }
    report.status = ReadReport::Status::kLimit;
    report.message = "out of memory after " + std::to_string(report.lines_total) +
                     " lines (" + std::to_string(report.samples_read) +
                     " samples): keep fewer with max_samples";
  }
  if (!report.ok()) {
    // Never hand back a partial set with an error status.
    const auto names = samples->column_names;
    *samples = Samples();
    samples->column_names = names;
  }
  return report;
}

}  // namespace

ReadReport read_samples_streaming(std::istream& input, const ReadOptions& options,
                                  const SampleSink& sink, Samples* samples) {
  return read(input, options, &sink, samples);
}

}  // namespace internal

ReadReport read_samples(std::istream& input, const ReadOptions& options,
                        Samples* samples) {
  return internal::read(input, options, nullptr, samples);
}

ReadReport read_samples(const std::string& path, const ReadOptions& options,
                        Samples* samples) {
  if (path == "-") return read_samples(std::cin, options, samples);
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    ReadReport report;
    *samples = Samples();
    report.status = ReadReport::Status::kIoError;
    report.message = "cannot read '" + path + "': it is a directory";
    return report;
  }
  std::ifstream file(path, std::ios::binary);
  if (!file) {
    ReadReport report;
    *samples = Samples();
    report.status = ReadReport::Status::kIoError;
    report.message = "cannot open '" + path + "': " + std::strerror(errno);
    return report;
  }
  return read_samples(file, options, samples);
}

}  // namespace magcal
