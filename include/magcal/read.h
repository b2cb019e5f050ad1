// Readers for the formats people log magnetometer data in.
//
// Accepted: the thesis's "MagX,MagY,MagZ" lines; comma, tab, semicolon or whitespace
// separated text; an optional header row with magnetometer, accelerometer, gyroscope and
// time columns found by name, and an optional row of units under it ("s;uT;uT;uT");
// timestamp or other leading columns; preamble lines before the header ("Fs,50.00");
// '#' comments; CRLF; a UTF-8 BOM; trailing blank lines. Numbers are parsed with
// std::from_chars. Malformed lines are skipped and counted (or fail with strict).
// An accelerometer logged in a file of its own, with its own timestamps, is merged by
// time (ReadOptions::accel_file).
// These functions never throw for bad data: they return a ReadReport with a status.
#ifndef MAGCAL_READ_H_
#define MAGCAL_READ_H_

#include <array>
#include <cstddef>
#include <cstdint>
#include <istream>
#include <optional>
#include <string>
#include <vector>

#include "magcal/samples.h"

namespace magcal {

struct ReadOptions {
  // Magnetometer columns: three header names ("mx,my,mz", matched case-insensitively)
  // or three 1-based indices ("7,8,9"). Empty: detect them from a header row by name
  // (mag_x, mx, m_x, MagX, mag_x_uT, imu_mag_x, "mag x (uT)"... case insensitive); with
  // no such header, a 3-column file uses its three columns and a 4-column file its last
  // three (a leading timestamp or counter) while its first column never decreases; at
  // the first line where it does (x, y, z, temperature, say) reading stops with
  // kBadColumns. Wider files without a header are refused (kBadColumns): guessing there
  // would fit the wrong sensor. Columns the header names as another sensor (acc_x,
  // gyr_x...) are never taken for the magnetometer, not even when named here. Without a
  // header (or under one that names no sensor), three columns whose magnitude about the
  // origin stays at 1 g (1, 9.81 or 1000: g, m/s^2, mg) in directions all round are an
  // accelerometer and are refused (kBadColumns) unless named here.
  std::vector<std::string> columns;
  // Accelerometer and gyroscope columns, as columns: three names or three 1-based
  // indices. Empty: detect them by name (acc_x, accel_x, ax, a_x, acc_x_mps2,
  // "Accel X (g)"...; gyr_x, gyro_x, gx, g_x, gyr_x_radps, "Gyro X (deg/s)"...), and
  // read none when the header names none. They go to Samples::accel and ::gyro; a value
  // missing there is NaN, never a dropped magnetometer sample. With accel_file, they
  // choose the columns of that file.
  std::vector<std::string> accel_columns;
  std::vector<std::string> gyro_columns;
  // A second log holding the accelerometer (and gyroscope) with its own time column,
  // e.g. an MPU6050 logged beside an HMC5883L: read and merged onto the magnetometer's
  // times while the magnetometer log is read (memory stays bounded), by linear
  // interpolation between its two samples around each magnetometer time. Both logs need
  // a header naming a time column, on one clock (kBadColumns otherwise). Empty: none.
  // Its accelerometer and gyroscope replace any in the magnetometer log.
  std::string accel_file;
  // A magnetometer time between two accel_file samples further apart than this many
  // accelerometer periods (the mean interval of the 64 before them; judged once 16 are
  // known) gets NaN, as do times before the file's first sample or after its last. 10:
  // host timestamps of buffered sensors come in bursts (the MPU6050 of the sensor-fusion
  // recordings: 2 ms apart within a burst, 60 ms, 6 mean periods, between bursts), while
  // a dropout is longer (0.13 and 0.25 s there).
  double accel_max_gap_periods = 10.0;
  // Any malformed line is an error (status kMalformed) instead of being skipped.
  bool strict = false;
  // Longest accepted line in bytes, terminator excluded. 1 MiB: far above any real log
  // line, small enough that binary garbage with no newline cannot exhaust memory.
  std::size_t max_line_bytes = std::size_t{1} << 20;
  // Most fields in a line. 4096: wide IMU logs have tens of columns.
  std::size_t max_columns = 4096;
  // Largest accepted |value| in a magnetometer column, input units. 1e9: a 32-bit
  // ADC reads at most 2^31 counts but real magnetometers are 16 to 20 bit (< 1.1e6
  // counts), and 1e9 nT is 1 T, far beyond any magnetometer's range. A larger number
  // (1e308, say) is corruption, and it would wreck the fit's conditioning. Beyond it an
  // accelerometer or gyroscope value is NaN.
  double max_abs_value = 1e9;
  // Keep at most this many samples, chosen to preserve coverage of the sphere rather
  // than the first N: with max_samples >= CoverageOptions().cells (100) every coverage
  // cell the whole input visits keeps a sample (about a robust centre; the fit's frame
  // can move a few boundary cells). 0 keeps all; otherwise 10 to kMaxSamplesLimit.
  std::int64_t max_samples = 0;
  // Largest accepted max_samples. 1e8: 11 days of a 100 Hz log, 100 times the 10^6
  // samples the fit is sized for; a larger value is a typo or a "no limit" meant as 0,
  // and it keeps the subsampler's counts (2 x max_samples) far from overflow.
  static constexpr std::int64_t kMaxSamplesLimit = 100000000;
  // How many malformed lines are reported individually in ReadReport::errors.
  int max_reported_errors = 5;

  // False, with the reason, when columns (or accel_columns, gyro_columns) is neither
  // empty nor three names or three 1-based indices, two of them share a column, a limit
  // is zero, max_samples is outside 0 or 10..kMaxSamplesLimit, accel_file is "-", or
  // accel_max_gap_periods is not above 1.
  bool Validate(std::string* error) const;
};

struct LineError {
  std::int64_t line = 0;  // 1-based line number
  std::string reason;     // e.g. "2 fields, expected at least 3 numeric"
};

// The sensors whose columns a log can hold.
enum class Sensor { kMagnetometer, kAccelerometer, kGyroscope };
// "magnetometer", "accelerometer", "gyroscope".
const char* to_string(Sensor sensor);

// Three columns of one sensor, as the reader found them.
struct SensorColumns {
  Sensor sensor = Sensor::kMagnetometer;
  // The x, y, z header names, or "column N" (1-based) without a header.
  std::array<std::string, 3> names;
  std::array<std::int64_t, 3> columns{};  // 1-based column numbers
  // Canonical units the names (or the units row) give: "uT", "gauss", "m/s^2", "g",
  // "deg/s", "rad/s", "counts"...; "" when unknown or not the same for the three.
  std::string units;
  // Read into Samples. False for a group found but not read: a second magnetometer, or
  // the sensors of a log refused for having no magnetometer.
  bool used = false;

  // E.g. "accelerometer acc_x_g,acc_y_g,acc_z_g (2,3,4) g".
  std::string Describe() const;
};

// How ReadOptions::accel_file was read and merged.
struct AccelFileReport {
  std::string path;
  std::string layout;  // as ReadReport::layout
  std::int64_t lines_total = 0;
  std::int64_t samples_read = 0;  // accelerometer samples parsed
  std::int64_t lines_skipped = 0;
  std::vector<LineError> errors;  // its first few malformed lines
  std::vector<SensorColumns> sensor_columns;
  double first_time_s = 0.0;  // the time span of its samples, seconds
  double last_time_s = 0.0;
  // Magnetometer samples (all read, before max_samples) given an interpolated
  // accelerometer value, and those given NaN: before its first time, after its last,
  // inside a gap (accel_max_gap_periods), or without a usable time of their own (not a
  // number, or earlier than an earlier sample's: the merge only moves forward).
  std::int64_t matched = 0;
  std::int64_t before_start = 0;
  std::int64_t after_end = 0;
  std::int64_t in_gaps = 0;
  std::int64_t without_time = 0;
};

struct ReadReport {
  enum class Status {
    kOk,              // at least one sample read
    kIoError,         // file missing or unreadable
    kNoSamples,       // readable, but no usable sample (empty, header only, garbage)
    kMalformed,       // strict mode and a malformed line was seen
    kBadColumns,      // columns not found, or no header and too many columns to guess
    kLimit,           // strict mode and a line broke max_line_bytes or max_columns, or
                      // out of memory
    kInvalidOptions,  // ReadOptions::Validate failed
  };
  Status status = Status::kOk;
  // One sentence a user can act on; empty when kOk and nothing was skipped.
  std::string message;
  std::int64_t lines_total = 0;         // lines seen, including header, comments, blanks
  std::int64_t samples_read = 0;        // samples parsed (before max_samples subsampling)
  std::int64_t samples_kept = 0;        // samples in Samples::raw
  std::int64_t lines_skipped = 0;       // malformed data lines skipped
  std::vector<LineError> errors;        // the first few malformed lines
  std::string header_line;              // the header row found, if any
  std::int64_t header_line_number = 0;  // its 1-based line number, 0 when none
  // How the input was read, e.g. "comma separated; header on line 3; columns
  // mx,my,mz (1,2,3)". Filled when a layout was found.
  std::string layout;
  bool subsampled = false;  // max_samples reduced the set
  int subsample_cells = 0;  // direction cells the subsample was spread over
  // Every group of three columns the header names as one sensor (mag_x.., acc_x..,
  // gyr_x..), and those chosen by ReadOptions, in column order; the ones read have
  // used = true. A log with two magnetometers lists both (the second unused); a log
  // refused for having no magnetometer lists what it has. Filled whatever the status,
  // once a header or the first data line was seen.
  std::vector<SensorColumns> sensor_columns;
  // Set when ReadOptions::accel_file was given (and could be opened).
  std::optional<AccelFileReport> accel_file;

  bool ok() const { return status == Status::kOk; }
  // E.g. "14326 samples from 14327 lines; skipped 2 malformed (line 5: non-finite
  // value)".
  std::string BriefReport() const;
  // The group of `sensor` read into Samples, or nullptr.
  const SensorColumns* used_columns(Sensor sensor) const;
  // The columns read and the other sensor groups found, for a report: e.g.
  // "magnetometer mag1_x,mag1_y,mag1_z (2,3,4) uT; not used: magnetometer
  // mag2_x,mag2_y,mag2_z (5,6,7) uT". Empty when no columns are known.
  std::string DescribeColumns() const;
};

// "ok", "io error", "no samples", "malformed", "bad columns", "limit", "invalid options".
const char* to_string(ReadReport::Status status);

// Reads samples from a file; "-" reads standard input.
ReadReport read_samples(const std::string& path, const ReadOptions& options,
                        Samples* samples);

// Reads samples from a stream.
ReadReport read_samples(std::istream& input, const ReadOptions& options,
                        Samples* samples);

}  // namespace magcal

#endif  // MAGCAL_READ_H_
