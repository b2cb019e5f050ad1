// Raw samples as read from a log, and what the reader did with each line.
#ifndef MAGCAL_SAMPLES_H_
#define MAGCAL_SAMPLES_H_

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace magcal {

// N raw magnetometer samples, one per column, in the input's units.
struct Samples {
  Eigen::Matrix3Xd raw;
  // 1-based line number in the input of each column of raw; same length as raw.cols().
  std::vector<std::int64_t> line_numbers;
  // Names of the three columns used, e.g. {"mag_x_uT", "mag_y_uT", "mag_z_uT"}, or
  // {"column 1", "column 2", "column 3"} when the file has no header.
  std::array<std::string, 3> column_names;
  // Units parsed from the column names ("uT", "gauss", "mG", "nT", "counts"...), or empty.
  std::string units;
  // Optional host time per sample in seconds (a "t", "time", "t_s" column), else empty.
  std::vector<double> time_s;

  std::int64_t size() const { return raw.cols(); }
};

struct ReadOptions {
  // Magnetometer columns: three header names ("mx,my,mz") or three 1-based indices
  // ("7,8,9"). Empty: detect from the header (mag_x, mx, MagX, mag_x_uT... case
  // insensitive), else use the last three numeric columns of a 3-column file, else the
  // first three numeric columns... (see read.cc for the exact rule).
  std::vector<std::string> columns;
  // Any malformed line is an error (status kMalformed) instead of being skipped.
  bool strict = false;
  // Longest accepted line in bytes, terminator excluded. 1 MiB: far above any real log
  // line, small enough that binary garbage with no newline cannot exhaust memory.
  std::size_t max_line_bytes = std::size_t{1} << 20;
  // Most fields in a line. 4096: wide IMU logs have tens of columns.
  std::size_t max_columns = 4096;
  // Keep at most this many samples, chosen to preserve coverage of the sphere rather
  // than the first N. 0 keeps all.
  std::int64_t max_samples = 0;
  // How many malformed lines are reported individually in ReadReport::errors.
  int max_reported_errors = 5;
};

struct LineError {
  std::int64_t line = 0;  // 1-based line number
  std::string reason;     // e.g. "2 fields, expected at least 3 numeric"
};

struct ReadReport {
  enum class Status {
    kOk,           // at least one sample read
    kIoError,      // file missing or unreadable
    kNoSamples,    // readable, but no usable sample
    kMalformed,    // strict mode and a malformed line was seen
    kBadColumns,   // --columns names or indices not found / invalid
    kLimit,        // a reader limit was exceeded in a way that stops reading
  };
  Status status = Status::kOk;
  // One sentence a user can act on; empty when kOk and nothing was skipped.
  std::string message;
  std::int64_t lines_total = 0;    // lines seen, including header, comments, blanks
  std::int64_t samples_read = 0;   // samples parsed (before max_samples subsampling)
  std::int64_t samples_kept = 0;   // samples in Samples::raw
  std::int64_t lines_skipped = 0;  // malformed data lines skipped
  std::vector<LineError> errors;   // the first few malformed lines
  std::string header_line;         // the header row found, if any
  bool subsampled = false;         // max_samples reduced the set

  bool ok() const { return status == Status::kOk; }
  // E.g. "14326 samples from 14327 lines; skipped 2 malformed (line 5: non-finite value)".
  std::string BriefReport() const;
};

}  // namespace magcal

#endif  // MAGCAL_SAMPLES_H_
