// Pieces of the sample reader, exposed to tests/read_test.cc.
#ifndef MAGCAL_READ_INTERNAL_H_
#define MAGCAL_READ_INTERNAL_H_

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <istream>
#include <string>
#include <string_view>
#include <vector>

#include "magcal/samples.h"

namespace magcal {
namespace internal {

// Splits a stream into lines ending in "\n", "\r\n" or "\r", through a fixed buffer. A
// line longer than max_line_bytes is discarded as it streams and flagged as overlong,
// so memory stays bounded whatever the input.
class LineReader {
 public:
  static constexpr std::size_t kBufferBytes = 64 * 1024;

  LineReader(std::istream& input, std::size_t max_line_bytes);
  // Next line without its terminator, valid until the next call. False at the end.
  bool Next(std::string_view* line, bool* overlong);
  // 1-based number of the line last returned.
  std::int64_t line_number() const { return line_number_; }

 private:
  bool Refill();

  std::istream& input_;
  std::size_t max_line_bytes_;
  std::vector<char> buffer_;
  std::size_t begin_ = 0;
  std::size_t end_ = 0;
  bool eof_ = false;
  bool pending_cr_ = false;
  std::string line_;
  std::int64_t line_number_ = 0;
};

// ';' if the line has one, else '\t', else ',', else ' ' (runs of blanks).
char detect_separator(std::string_view line);
const char* separator_name(char separator);

// Splits on separator (' ' = runs of blanks), trimming blanks and surrounding quotes.
// False when there are more than max_fields fields.
bool split_fields(std::string_view line, char separator, std::size_t max_fields,
                  std::vector<std::string_view>* fields);

enum class NumberKind { kFinite, kNonFinite, kOutOfRange, kNotANumber };
// std::from_chars on the whole (trimmed) field; a leading '+' is allowed. With
// decimal_comma, ',' is read as the decimal point (semicolon-separated files).
// Underflow ("1e-400") reads as 0; overflow ("1e400") is kOutOfRange.
NumberKind parse_number(std::string_view field, bool decimal_comma, double* value);

// Keeps every sample, or, with max_samples > 0, at most about max_samples of them chosen
// to preserve the coverage of directions: whenever 2 x max_samples are held, their
// directions about a robust centre are binned into equal-area cells (coverage_cell(),
// on a grid that refines the fit's coverage grid of CoverageOptions().cells cells) and
// each cell keeps an equal share (all of a sparse cell), evenly spaced in time. With
// max_samples >= CoverageOptions().cells every coverage cell that held a sample (about
// the robust centre) still holds one. Memory: O(max_samples).
class Subsampler {
 public:
  explicit Subsampler(std::int64_t max_samples);
  void Add(const Eigen::Vector3d& raw, std::int64_t line, double time);
  // Final reduction to max_samples.
  void Finish();

  std::int64_t size() const { return static_cast<std::int64_t>(lines_.size()); }
  const std::vector<double>& xyz() const { return xyz_; }  // x0 y0 z0 x1 y1 z1...
  const std::vector<std::int64_t>& lines() const { return lines_; }
  const std::vector<double>& times() const { return times_; }
  bool reduced() const { return reduced_; }
  // Cells of the finer grid used by the last reduction, 0 before any.
  int cells() const { return cells_; }

 private:
  void Reduce();

  std::int64_t max_samples_;
  std::vector<double> xyz_;
  std::vector<std::int64_t> lines_;
  std::vector<double> times_;
  bool reduced_ = false;
  int cells_ = 0;
};

// Receives each sample as soon as it is parsed: raw (input units), its 1-based line, and
// its time in seconds (NaN when the input has no time column). Returns false to stop.
using SampleSink =
    std::function<bool(const Eigen::Vector3d& raw, std::int64_t line, double time_s)>;

// read_samples() without collecting: the same parsing, but each sample goes to `sink`, so
// memory stays bounded whatever the input (for magcal_fit --apply). options.max_samples
// is ignored. On return *samples holds the column names and units only (raw is empty) and
// report.samples_kept counts the samples passed to sink. When sink returns false, reading
// stops with status kIoError.
ReadReport read_samples_streaming(std::istream& input, const ReadOptions& options,
                                  const SampleSink& sink, Samples* samples);

}  // namespace internal
}  // namespace magcal

#endif  // MAGCAL_READ_INTERNAL_H_
