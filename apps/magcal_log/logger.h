// magcal_log's reading side: bytes from the port -> lines -> parsed samples -> CSV rows.
//
// Everything here runs on the reading thread and never waits for anything but the
// port and the output file: status, coverage and fits run on the Monitor's thread
// (monitor.h), which receives copies of the samples.
#ifndef MAGCAL_APPS_MAGCAL_LOG_LOGGER_H_
#define MAGCAL_APPS_MAGCAL_LOG_LOGGER_H_

#include <Eigen/Core>
#include <array>
#include <csignal>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "device_fit.h"
#include "inertial.h"
#include "magcal/protocol.h"

namespace magcal::logger {

class Monitor;

// Splits a byte stream into lines at '\n'. A line longer than max_line bytes (a '\r'
// before the '\n' not counted) is not buffered whole: its first bytes are kept for the
// report and the rest discarded up to the next '\n'.
class LineSplitter {
 public:
  // on_line(line, too_long): line without its '\n' (with any '\r'); when too_long, only
  // the line's first bytes.
  using LineHandler = std::function<void(std::string_view line, bool too_long)>;

  explicit LineSplitter(std::size_t max_line = MAGCAL_PROTOCOL_MAX_LINE);

  // Feeds bytes; calls on_line for every line completed, in order. Stops early, leaving
  // the remaining bytes unconsumed, when on_line sets *stop; returns the bytes consumed.
  std::size_t feed(const char* data, std::size_t size, const LineHandler& on_line,
                   const bool* stop = nullptr);

  // Bytes of the unfinished line so far (all of them, counting discarded ones).
  std::size_t pending_bytes() const { return pending_bytes_; }
  // Its first bytes.
  std::string_view pending() const { return line_; }

 private:
  std::size_t max_line_;
  std::string line_;
  std::size_t pending_bytes_ = 0;
  bool too_long_ = false;
};

// Counts gaps in framed sequence numbers (uint32, wrapping).
class SequenceTracker {
 public:
  // Records `seq`; returns the samples missing just before it (0 when consecutive).
  std::uint32_t observe(std::uint32_t seq);

  std::int64_t missing() const { return missing_; }  // samples missing in all gaps
  std::int64_t gaps() const { return gaps_; }        // gaps of one or more samples
  // Repeated or backward sequence numbers (a device reset): not counted as losses.
  std::int64_t restarts() const { return restarts_; }

 private:
  bool has_last_ = false;
  std::uint32_t last_ = 0;
  std::int64_t missing_ = 0;
  std::int64_t gaps_ = 0;
  std::int64_t restarts_ = 0;
};

// Why a line was not logged as a sample; one counter each.
enum class BadReason {
  kGarbage,      // MAGCAL_LINE_BAD_SYNTAX
  kBadChecksum,  // MAGCAL_LINE_BAD_CHECKSUM
  kBadValue,     // MAGCAL_LINE_BAD_VALUE
  kTooLong,      // longer than MAGCAL_PROTOCOL_MAX_LINE
  kPartial,      // cut short: MAGCAL_LINE_PARTIAL, the first line when it is not valid
                 // (the port was opened mid-line), or bytes without '\n' at the end
  kCount
};
const char* to_string(BadReason reason);

struct LineCounts {
  std::int64_t lines = 0;     // lines received, terminated or not
  std::int64_t samples = 0;   // samples written to the CSV
  std::int64_t messages = 0;  // '#' device messages
  std::int64_t empty = 0;     // empty lines (not an error)
  std::array<std::int64_t, static_cast<int>(BadReason::kCount)> bad{};
  std::int64_t seq_missing = 0;   // samples missing from the framed sequence
  std::int64_t seq_gaps = 0;      // gaps in the framed sequence
  std::int64_t seq_restarts = 0;  // backward or repeated sequence numbers
  std::int64_t bytes = 0;         // bytes received
  std::int64_t reconnects = 0;    // --reconnect: times the port was reopened
  // The device's latest on-device calibration progress ($CALP, --device-fit): samples
  // it fitted and coverage cells covered of all; device_samples -1 before the first.
  std::int64_t device_samples = -1;
  std::int64_t device_cells_covered = 0;
  std::int64_t device_cells = 0;
  // Protocol 3's accelerometer and gyroscope ($IMU, inertial.h): samples logged with
  // them, $IMU lines no sample claimed, and what they say about the device now.
  std::int64_t inertial_samples = 0;
  std::int64_t inertial_unclaimed = 0;
  Motion motion;

  std::int64_t bad_total() const;
  // "garbage 2, bad checksum 1" (reasons with a non-zero count), or "none".
  std::string bad_text() const;
};

// The CSV file magcal_fit reads with no flags:
//   # magcal_log <version>: <port> at <baud> baud, started <UTC time>
//   t_s,mag_x,mag_y,mag_z,seq        (mag_x_<units>... when the units are known)
//   0.010234,-12.34,5.6,-40.15,17
// The header has the seq column when the first sample is framed, and the accelerometer
// and gyroscope columns acc_x_mps2,acc_y_mps2,acc_z_mps2,gyr_x_radps,gyr_y_radps,
// gyr_z_radps after it when a sample of the first kHeaderSamples (within kHeaderWait_s)
// came with them ($IMU): the first rows are held until then, since the line before the
// first sample is often cut (the port opened mid-line). A sample without them has empty
// cells there. Device messages become "# device: ..." comment lines. Values are the
// shortest decimal text that reads back as the same float ("5.60" reads back as "5.6").
class CsvWriter {
 public:
  CsvWriter() = default;
  ~CsvWriter();
  CsvWriter(const CsvWriter&) = delete;
  CsvWriter& operator=(const CsvWriter&) = delete;

  // Creates `path` as a recording (output_file.h): fails if it exists unless `force`, and
  // always if it is another recording in progress. On failure *error says why.
  bool open(const std::string& path, bool force, std::string* error);
  void set_units(const std::string& units) { units_ = units; }
  void write_comment(std::string_view text);
  // A sample, with its accelerometer and gyroscope when `inertial` is not null.
  void write_sample(double time_s, const magcal_sample& sample,
                    const magcal_inertial* inertial = nullptr);
  // fflush when at least `period_s` passed since the last flush; `now_s` any clock.
  void flush_if_due(double now_s, double period_s);
  // Flushes, fsyncs the file and its folder, closes. False with *error on failure.
  bool close(std::string* error);
  bool is_open() const { return file_ != nullptr; }
  bool failed() const { return failed_; }
  const std::string& path() const { return path_; }
  bool has_inertial_columns() const { return has_inertial_columns_; }

  static constexpr std::size_t kHeaderSamples = 4;
  static constexpr double kHeaderWait_s = 1.0;

 private:
  // A comment line (with its "\n"), or a sample when `comment` is empty.
  struct Held {
    std::string comment;
    double time_s;
    magcal_sample sample;
    std::optional<magcal_inertial> inertial;
  };
  void put(std::string_view text);
  void write_row(double time_s, const magcal_sample& sample,
                 const magcal_inertial* inertial);
  // Writes the header, with the inertial columns or not, and what was held.
  void release_held(bool inertial_columns);

  std::FILE* file_ = nullptr;
  std::string path_;
  std::string units_;
  bool header_written_ = false;
  bool has_seq_column_ = false;
  bool has_inertial_columns_ = false;
  std::vector<Held> held_;  // before the header
  std::size_t held_samples_ = 0;
  double held_since_s_ = 0.0;
  bool failed_ = false;
  int write_errno_ = 0;
  double last_flush_s_ = 0.0;
  bool dirty_ = false;
};

struct LoggerOptions {
  std::int64_t max_samples = 0;  // stop after this many samples; 0: no limit
  double duration_s = 0.0;       // stop after this long, seconds; 0: no limit
  bool verbose = false;          // report every bad line and every sequence gap
  double flush_period_s = 0.5;   // at most this long between flushes (issue: <= 1 s)
  // Poll timeout, seconds: how late a --duration stop or a flush can be. 0.1 s.
  double poll_period_s = 0.1;
  // --device-fit: send 's' with the first sample, and at the stop 'e', then 'g', each
  // answer awaited at most device_timeout_s. 20 s: the LPC1768 fits in about a second,
  // so this only bounds the wait for a device that never answers (protocol 1).
  bool device_fit = false;
  double device_timeout_s = 20.0;
  // --reconnect (reconnect.h): on a hang-up, reopen the port with this (its descriptor,
  // or -1 and why) every reconnect_retry_s until it works or the session stops; empty:
  // a hang-up ends the session.
  std::function<int(std::string* error)> reopen;
  double reconnect_retry_s = 0.2;
};

enum class StopReason {
  kSamples,    // --samples reached
  kDuration,   // --duration elapsed
  kCoverage,   // --until-coverage reached
  kSignal,     // SIGINT, SIGTERM or SIGHUP
  kHangUp,     // the device went away: EOF, EIO or POLLHUP
  kReadError,  // another read error
  kWriteError  // the CSV could not be written
};
const char* to_string(StopReason reason);

struct LoggerResult {
  StopReason reason = StopReason::kHangUp;
  std::string message;  // e.g. "read error: ..." or "device hung up (EOF)"
  LineCounts counts;
  double elapsed_s = 0.0;
  // --device-fit: what the device said, the samples logged when 'e' was sent (-1: not
  // sent), and why its answers are missing ("" when it answered).
  DeviceFitTracker device;
  std::int64_t device_end_sample = -1;
  std::string device_message;
  // The samples received after the stop while awaiting the device (not logged): the
  // device was ahead by the lines in flight, and fitted those too.
  std::vector<Eigen::Vector3f> device_tail;
};

// Reads `port_fd` (non-blocking) until a stop condition, writing samples to `csv` and
// handing copies to `monitor` (may be null). `wake_fd` (may be -1) is polled too: a
// byte there means "check the stop flags" (signals, coverage). `signal_received` is set
// by the signal handler (stop_signals.h). Every complete line received before the stop is
// processed: on a signal, what the port already holds is drained first.
LoggerResult run_logger(int port_fd, int wake_fd,
                        const volatile std::sig_atomic_t* signal_received,
                        const LoggerOptions& options, CsvWriter* csv, Monitor* monitor);

// --device-fit, after the stop: ends the device's run with 'e' and reads its result into
// `device` (the session's tracker, fed by `read_available`, which reads what the port
// holds and returns false when it is done), then reads the calibration it applies with
// 'g', each answer awaited at most options.device_timeout_s; `publish` after each read.
// Sets result->device_message when an answer is missing. Returns false when the device
// hung up meanwhile. (device_fit.cc)
bool await_device_answers(int port_fd, const LoggerOptions& options,
                          const std::function<bool()>& read_available,
                          const std::function<void()>& publish,
                          const DeviceFitTracker& device, LoggerResult* result);

// Printable excerpt of a line for messages: control bytes as \xNN, at most `max` chars.
std::string excerpt(std::string_view line, std::size_t max = 60);

}  // namespace magcal::logger

#endif  // MAGCAL_APPS_MAGCAL_LOG_LOGGER_H_
