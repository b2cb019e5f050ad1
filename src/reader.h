// The reader's state machine: from lines to samples. Each line is a comment, a header, a
// units row, a preamble line or a data line; the first header or data line fixes the
// layout (the separator and the columns), and every data line after it gives one sample
// or one malformed-line error. The samples go to a Subsampler (read_samples) or to a
// sink (read_samples_streaming, and the accelerometer file of AccelMerge), and the
// ReadReport says what was done with each line.
#ifndef MAGCAL_SRC_READER_H_
#define MAGCAL_SRC_READER_H_

#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <istream>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "column_names.h"
#include "line_reader.h"
#include "magcal/read.h"
#include "subsample.h"

namespace magcal::internal {

class AccelMerge;

// What a Reader reads: a magnetometer log (accelerometer and gyroscope beside it when
// present), or the accelerometer file of ReadOptions::accel_file (gyroscope beside it;
// a time column required, never decreasing).
enum class Role { kMagnetometer, kAccelFile };

// One data line's values. primary is the role's sensor (input units); time_s, accel and
// gyro are NaN where the line (or the layout) has none.
struct Row {
  Eigen::Vector3d primary;
  std::int64_t line = 0;
  double time_s = 0.0;
  Eigen::Vector3d accel;
  Eigen::Vector3d gyro;
};
// Receives each row as soon as it is parsed. Returns false to stop.
using RowSink = std::function<bool(const Row& row)>;

// Where the values are in a data line.
struct Layout {
  char separator = ',';
  std::array<std::size_t, 3> primary{0, 1, 2};  // 0-based field indices
  std::optional<std::array<std::size_t, 3>> accel;
  std::optional<std::array<std::size_t, 3>> gyro;
  std::optional<std::size_t> time;
  double time_scale = 1.0;
  bool time_has_unit = false;  // the time column's name gave its unit
  std::size_t min_fields = 3;
  // No header and 4 columns: field 1 is taken for a timestamp or counter only while it
  // never decreases (checked on every line).
  bool leading_counter = false;
  // The primary columns were taken by position (no header names them and the user did
  // not choose them): checked for an accelerometer's data at the end.
  bool by_position = false;
};

// Reads one input into *samples and *report (both must outlive the reader). With a sink,
// each row goes to it instead of into *samples. With a merge (Role::kMagnetometer), the
// accelerometer and gyroscope come from it, interpolated to each row's time.
// Precondition: options.Validate().
class Reader {
 public:
  Reader(const ReadOptions& options, Role role, ReadReport* report, Samples* samples,
         const RowSink* sink = nullptr, AccelMerge* merge = nullptr);

  // Reads to the end, or to the first line that stops reading (report->status says why).
  void Run(std::istream& input);
  // The same, a line at a time: Begin(), then Step() until it returns false (the end,
  // with Finish() done, or a line that stopped reading).
  void Begin(std::istream& input);
  bool Step();

 private:
  // Returns false when reading must stop (report_ status set).
  bool HandleLine(std::string_view line, bool overlong);
  bool HandleFirstLines(std::string_view line, char separator);
  bool Fail(ReadReport::Status status, std::string message);
  bool Malformed(std::string reason, ReadReport::Status strict_status);
  bool ParseData(const std::vector<std::string_view>& fields, std::string_view line);
  // The line's time in seconds (NaN without a time column). False, with the reason,
  // when Role::kAccelFile and the time is not a number or goes back.
  bool ParseTime(const std::vector<std::string_view>& fields, bool decimal_comma,
                 double* time, std::string* problem);
  bool CheckLeadingCounter(const std::vector<std::string_view>& fields,
                           bool decimal_comma);
  bool Emit(const Row& row);
  bool has_accel() const;  // rows carry an accelerometer into Samples
  bool has_gyro() const;
  void Finish();
  bool FinishMerge();
  void FinishSamples();
  std::string FinishMessage(const std::string& skipped) const;
  void ExplainNoSamples(const std::string& skipped);
  // "columns mx,my,mz", the columns the user named.
  std::string NamedColumns() const;
  const char* PrimaryName() const;

  // Header, units row and layouts without a header (reader_layout.cc).
  enum class HeaderResult { kNotHeader, kHeader, kStop };
  HeaderResult TryHeader(const std::vector<std::string_view>& fields,
                         std::string_view line);
  std::string NoAccelHeader() const;
  bool CheckChosenColumns(const std::vector<std::string_view>& fields,
                          const HeaderColumns& header);
  bool TryUnitsRow(const std::vector<std::string_view>& fields);
  bool StartWithoutHeader(std::size_t field_count, char separator);
  bool RefuseOtherSensors(std::size_t field_count);
  bool RefuseWide(std::size_t field_count);
  std::string SuggestColumns(std::size_t field_count) const;
  bool CheckNotGravity();
  void SetColumns(const std::vector<std::string_view>& names,
                  const HeaderColumns& header);
  std::string DescribeLayout() const;

  const ReadOptions& options_;
  const Role role_;
  ReadReport& report_;
  Samples& samples_;
  HeaderRequest request_;
  Subsampler subsampler_;
  std::istream* input_ = nullptr;
  std::unique_ptr<LineReader> lines_;
  bool done_ = false;
  std::int64_t line_number_ = 0;
  std::optional<Layout> layout_;
  std::vector<std::string_view> fields_;
  // The line after the header may be a row of units ("s;uT;uT;uT").
  bool units_row_next_ = false;
  std::int64_t units_row_line_ = 0;
  // The last text line seen before any data: a header whose names we did not recognise.
  std::string candidate_header_;
  std::int64_t candidate_header_line_ = 0;
  std::vector<std::string> candidate_names_;
  std::int64_t data_lines_ = 0;     // lines that were meant as data
  std::int64_t comment_lines_ = 0;  // blank or '#'
  std::int64_t text_lines_ = 0;     // non-numeric lines before the layout
  bool all_times_ = true;
  // The times of the first and last rows with one (Role::kAccelFile: they never
  // decrease).
  std::optional<double> first_time_;
  std::optional<double> last_time_;
  std::int64_t last_time_line_ = 0;
  // Layout::leading_counter: the last value of field 1 and its line.
  std::optional<double> last_leading_;
  std::int64_t last_leading_line_ = 0;
  const RowSink* sink_ = nullptr;  // streaming: rows go here, not to subsampler_
  AccelMerge* merge_ = nullptr;
  std::int64_t streamed_ = 0;
  // Said in the message once reading ends well (a second magnetometer, say).
  std::vector<std::string> notes_;
  // Accelerometer and gyroscope values that could not be used (the sample keeps its
  // magnetometer; that sensor's value is NaN): the first few and how many, for the
  // message.
  struct SecondaryProblems {
    std::vector<LineError> first;
    std::int64_t count = 0;
  };
  SecondaryProblems accel_problems_, gyro_problems_;
  Eigen::Vector3d SecondaryValues(
      const std::vector<std::string_view>& fields,
      const std::optional<std::array<std::size_t, 3>>& columns, bool decimal_comma,
      SecondaryProblems* problems) const;
};

// 1-based "2,3,4" of 0-based fields.
std::string column_numbers(const std::array<std::size_t, 3>& fields);

}  // namespace magcal::internal

#endif  // MAGCAL_SRC_READER_H_
