#include "logger.h"

#include <poll.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <ctime>
#include <optional>
#include <vector>

#include "magcal/export.h"
#include "monitor.h"
#include "reconnect.h"
#include "text.h"

namespace magcal::logger {

// ---- LineSplitter -------------------------------------------------------------------

LineSplitter::LineSplitter(std::size_t max_line) : max_line_(max_line) {
  line_.reserve(max_line + 2);
}

std::size_t LineSplitter::feed(const char* data, std::size_t size,
                               const LineHandler& on_line, const bool* stop) {
  std::size_t i = 0;
  while (i < size) {
    if (stop != nullptr && *stop) break;
    const char* newline = static_cast<const char*>(std::memchr(data + i, '\n', size - i));
    const std::size_t end =
        newline == nullptr ? size : static_cast<std::size_t>(newline - data);
    // Keep up to max_line + 1 bytes (room for a '\r'); beyond that the line is too long
    // whatever comes next.
    const std::size_t room =
        max_line_ + 1 > line_.size() ? max_line_ + 1 - line_.size() : 0;
    const std::size_t take = std::min(room, end - i);
    line_.append(data + i, take);
    if (end - i > take) too_long_ = true;
    pending_bytes_ += end - i;
    i = end;
    if (newline == nullptr) break;
    ++i;  // the '\n'
    const bool too_long = too_long_;
    std::string line;
    line.swap(line_);
    line_.reserve(max_line_ + 2);
    too_long_ = false;
    pending_bytes_ = 0;
    on_line(line, too_long);
  }
  return i;
}

// ---- SequenceTracker ----------------------------------------------------------------

std::uint32_t SequenceTracker::observe(std::uint32_t seq) {
  std::uint32_t missing = 0;
  if (has_last_) {
    const std::uint32_t step = seq - last_;  // wraps: 0 -> 1 after 4294967295 is 1
    if (step == 0 || step > 0x80000000u) {
      ++restarts_;  // repeated or backwards: the device restarted its count
    } else if (step > 1) {
      missing = step - 1;
      missing_ += missing;
      ++gaps_;
    }
  }
  has_last_ = true;
  last_ = seq;
  return missing;
}

// ---- Counts -------------------------------------------------------------------------

const char* to_string(BadReason reason) {
  switch (reason) {
    case BadReason::kGarbage:
      return "garbage";
    case BadReason::kBadChecksum:
      return "bad checksum";
    case BadReason::kBadValue:
      return "bad value";
    case BadReason::kTooLong:
      return "too long";
    case BadReason::kPartial:
      return "partial";
    case BadReason::kCount:
      break;
  }
  return "unknown";
}

std::int64_t LineCounts::bad_total() const {
  std::int64_t total = 0;
  for (const std::int64_t count : bad) total += count;
  return total;
}

std::string LineCounts::bad_text() const {
  std::string text;
  for (int i = 0; i < static_cast<int>(BadReason::kCount); ++i) {
    if (bad[i] == 0) continue;
    if (!text.empty()) text += ", ";
    text += to_string(static_cast<BadReason>(i));
    text += ' ';
    text += std::to_string(bad[i]);
  }
  return text.empty() ? "none" : text;
}

// ---- The reading loop ---------------------------------------------------------------

const char* to_string(StopReason reason) {
  switch (reason) {
    case StopReason::kSamples:
      return "--samples reached";
    case StopReason::kDuration:
      return "--duration elapsed";
    case StopReason::kCoverage:
      return "--until-coverage reached";
    case StopReason::kSignal:
      return "interrupted";
    case StopReason::kHangUp:
      return "device hung up";
    case StopReason::kReadError:
      return "read error";
    case StopReason::kWriteError:
      return "write error";
  }
  return "unknown";
}

std::string excerpt(std::string_view line, std::size_t max) {
  std::string text;
  for (const char c : line) {
    if (text.size() >= max) {
      text += "...";
      break;
    }
    const unsigned char byte = static_cast<unsigned char>(c);
    if (byte >= 0x20 && byte < 0x7F) {
      text += c;
    } else {
      static const char kHex[] = "0123456789abcdef";
      text += "\\x";
      text += kHex[byte >> 4];
      text += kHex[byte & 0xF];
    }
  }
  return text;
}

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

BadReason reason_for(magcal_line_kind kind) {
  switch (kind) {
    case MAGCAL_LINE_BAD_CHECKSUM:
      return BadReason::kBadChecksum;
    case MAGCAL_LINE_BAD_VALUE:
      return BadReason::kBadValue;
    case MAGCAL_LINE_TOO_LONG:
      return BadReason::kTooLong;
    case MAGCAL_LINE_PARTIAL:
      return BadReason::kPartial;
    default:
      return BadReason::kGarbage;
  }
}

class Session {
 public:
  Session(const LoggerOptions& options, int port_fd, CsvWriter* csv, Monitor* monitor)
      : options_(options),
        port_fd_(port_fd),
        csv_(csv),
        monitor_(monitor),
        start_(Clock::now()) {}

  // Handles one line; sets stop_ when --samples is reached.
  void on_line(std::string_view line, bool too_long, double time_s) {
    ++counts_.lines;
    const bool first = counts_.lines == lines_at_connect_ + 1;
    magcal_sample sample{};
    const magcal_line_kind kind =
        too_long ? MAGCAL_LINE_TOO_LONG
                 : magcal_protocol_parse(line.data(), line.size(), &sample);
    switch (kind) {
      case MAGCAL_LINE_SAMPLE:
        // After the stop, while awaiting the device's calibration: not part of the log,
        // but of what the device fitted.
        if (!recording_) {
          device_tail_.emplace_back(sample.x, sample.y, sample.z);
          return;
        }
        if (options_.device_fit && !start_sent_) {
          // The sensor streams, so the device can start its run now.
          start_sent_ = true;
          std::string error;
          if (!send_command(port_fd_, 's', &error)) post(error);
        }
        if (gap_.has_value()) {
          csv_->write_comment(gap_comment(*gap_, &sample, elapsed()));
          gap_.reset();
        }
        if (sample.has_seq) {
          last_seq_ = sample.seq;
          const std::uint32_t missing = sequence_.observe(sample.seq);
          if (missing > 0 && options_.verbose) {
            report("line " + std::to_string(counts_.lines) + ": sequence gap, " +
                   std::to_string(missing) + " sample(s) missing before seq " +
                   std::to_string(sample.seq));
          }
        }
        log_sample(time_s, sample);
        batch_.emplace_back(sample.x, sample.y, sample.z);
        if (options_.max_samples > 0 && counts_.samples >= options_.max_samples) {
          stop_ = true;
          reason_ = StopReason::kSamples;
        }
        return;
      case MAGCAL_LINE_MESSAGE: {
        ++counts_.messages;
        std::string_view text = line;
        while (!text.empty() && (text.back() == '\r')) text.remove_suffix(1);
        const std::string shown = excerpt(text, MAGCAL_PROTOCOL_MAX_LINE);
        csv_->write_comment("device: " + shown.substr(shown.find('#') + 1));
        post("device: " + shown);
        device_.on_message(text, counts_.samples);
        return;
      }
      case MAGCAL_LINE_CALIBRATION: {
        // An on-device calibration line (protocol 2): shown and kept, as messages are.
        ++counts_.messages;
        std::string_view text = line;
        while (!text.empty() && (text.back() == '\r')) text.remove_suffix(1);
        const std::string shown = excerpt(text, MAGCAL_PROTOCOL_MAX_LINE);
        csv_->write_comment("device: " + shown);
        magcal_cal_line calibration{};
        magcal_protocol_parse_calibration(line.data(), line.size(), &calibration);
        device_.on_calibration_line(calibration);
        if (calibration.type == MAGCAL_CAL_PROGRESS) {
          // Shown in the status line, not as a line of its own each second.
          counts_.device_samples = calibration.samples;
          counts_.device_cells_covered = calibration.cells_covered;
          counts_.device_cells = calibration.cells;
          return;
        }
        post("device: " + shown);
        return;
      }
      case MAGCAL_LINE_INERTIAL: {
        // Protocol 3: held for the sample that follows (inertial.h).
        magcal_inertial inertial{};
        magcal_protocol_parse_inertial(line.data(), line.size(), &inertial);
        if (recording_) pairing_.on_inertial(inertial);
        return;
      }
      case MAGCAL_LINE_EMPTY:
        ++counts_.empty;
        return;
      default:
        break;
    }
    // The port may have been opened in the middle of a line: an invalid first line is
    // most likely the tail of one, so it counts as partial.
    const BadReason reason = first ? BadReason::kPartial : reason_for(kind);
    ++counts_.bad[static_cast<int>(reason)];
    if (options_.verbose) {
      report("line " + std::to_string(counts_.lines) + ": " + to_string(reason) +
             (first && reason_for(kind) != BadReason::kPartial ? " (first line, joined "
                                                                 "mid-line)"
                                                               : "") +
             ": \"" + excerpt(line) + "\"");
    }
  }

  // Bytes left without '\n' when the stream ended: a partial line.
  void on_unterminated(std::string_view start, std::size_t bytes) {
    if (bytes == 0) return;
    ++counts_.lines;
    ++counts_.bad[static_cast<int>(BadReason::kPartial)];
    if (options_.verbose) {
      report("line " + std::to_string(counts_.lines) + ": partial (" +
             std::to_string(bytes) + " bytes without a line end at the end): \"" +
             excerpt(start) + "\"");
    }
  }

  // After each chunk: hand the samples and counts to the monitor, flush when due.
  void publish() {
    counts_.inertial_unclaimed = pairing_.unclaimed();
    counts_.motion = motion_.motion();
    counts_.seq_missing = sequence_.missing();
    counts_.seq_gaps = sequence_.gaps();
    counts_.seq_restarts = sequence_.restarts();
    const double now = elapsed();
    if (monitor_ != nullptr) {
      monitor_->add(batch_, counts_, now);
      for (std::string& message : messages_) monitor_->post(std::move(message));
    }
    batch_.clear();
    messages_.clear();
    csv_->flush_if_due(now, options_.flush_period_s);
  }

  double elapsed() const { return seconds_since(start_); }
  bool stop() const { return stop_; }
  const bool* stop_flag() const { return &stop_; }
  void request_stop(StopReason reason) {
    if (!stop_) {
      stop_ = true;
      reason_ = reason;
    }
  }
  StopReason reason() const { return reason_; }
  LineCounts& counts() { return counts_; }
  const DeviceFitTracker& device() const { return device_; }
  std::vector<Eigen::Vector3f>& device_tail() { return device_tail_; }
  // After the stop, --device-fit reads on for the device's answers: lines are handled
  // again, samples no longer logged.
  void await_device() {
    recording_ = false;
    stop_ = false;
  }
  void end_await() { stop_ = true; }

  // --reconnect: the port hung up (`why`); the gap's comment waits for the first sample
  // after the reopen, or the end.
  void hung_up(const std::string& why) {
    gap_ = Gap{elapsed(), utc_now_iso8601(), why, std::nullopt, last_seq_};
    post(why + ": waiting for the port to come back (--reconnect; Ctrl-C stops)");
  }
  void reopened(int port_fd) {
    port_fd_ = port_fd;
    gap_->back_s = elapsed();
    lines_at_connect_ = counts_.lines;  // its first line may be the tail of one
    ++counts_.reconnects;
    post(magcal_apps::format("port reopened after %.1f s; appending to ",
                             *gap_->back_s - gap_->gone_s) +
         csv_->path());
  }
  void notice(const std::string& text) { post(text); }
  // At the end: the comment of a gap no sample followed.
  void close_gap() {
    if (gap_.has_value()) csv_->write_comment(gap_comment(*gap_, nullptr, elapsed()));
    gap_.reset();
  }

  // The end in *result: the last counts published, the reason (a write error first), the
  // counts, the clock, the device's answers.
  void finish(LoggerResult* result) {
    publish();
    if (csv_->failed()) request_stop(StopReason::kWriteError);
    result->reason = reason_;
    if (reason_ == StopReason::kWriteError && result->message.empty()) {
      result->message = "writing " + csv_->path() + " failed";
    }
    result->counts = counts_;
    result->elapsed_s = elapsed();
    result->device = device_;
    result->device_tail = std::move(device_tail_);
  }

 private:
  // A sample to the CSV, with the accelerometer and gyroscope of its $IMU line if any.
  void log_sample(double time_s, const magcal_sample& sample) {
    const std::optional<magcal_inertial> inertial = pairing_.claim(sample);
    csv_->write_sample(time_s, sample, inertial ? &*inertial : nullptr);
    motion_.add(inertial ? &*inertial : nullptr);
    ++counts_.samples;
    if (inertial) ++counts_.inertial_samples;
  }
  void report(std::string text) { messages_.push_back(std::move(text)); }
  void post(std::string text) { messages_.push_back(std::move(text)); }

  const LoggerOptions& options_;
  int port_fd_;
  CsvWriter* csv_;
  Monitor* monitor_;
  Clock::time_point start_;
  LineCounts counts_;
  SequenceTracker sequence_;
  std::vector<Eigen::Vector3f> batch_;
  std::vector<std::string> messages_;
  bool stop_ = false;
  StopReason reason_ = StopReason::kHangUp;
  bool recording_ = true;
  bool start_sent_ = false;
  DeviceFitTracker device_;
  std::vector<Eigen::Vector3f> device_tail_;
  InertialPairing pairing_;
  MotionTracker motion_;
  std::optional<Gap> gap_;                 // --reconnect: the gap not yet marked
  std::optional<std::uint32_t> last_seq_;  // of the last framed sample
  std::int64_t lines_at_connect_ = 0;      // lines received before this connection
};

// --reconnect after a hang-up (`why`): waits for the port (reconnect.h). True when it
// was reopened, *port_fd the new descriptor; false with the session's stop reason set
// (a signal, --duration).
bool reconnect(const std::string& why, int wake_fd,
               const volatile std::sig_atomic_t* signal_received,
               const LoggerOptions& options, Session* session, LineSplitter* splitter,
               int* port_fd) {
  session->on_unterminated(splitter->pending(), splitter->pending_bytes());
  *splitter = LineSplitter();
  session->hung_up(why);
  session->publish();
  StopReason reason = StopReason::kHangUp;
  const int fd = wait_for_port(
      options.reopen, wake_fd, signal_received, options.duration_s,
      options.reconnect_retry_s, [session] { return session->elapsed(); },
      [session](const std::string& error) {
        session->notice("waiting: " + error);
        session->publish();
      },
      &reason);
  if (fd < 0) {
    session->request_stop(reason);
    return false;
  }
  *port_fd = fd;
  session->reopened(fd);
  session->publish();
  return true;
}

// --device-fit after a stop we chose (not a hang-up or an error): the bytes left unread
// at the stop, then the device's answers (await_device_answers). False when the device
// hung up meanwhile.
bool device_phase(int port_fd, const LoggerOptions& options, LineSplitter* splitter,
                  const std::string& unread, Session* session,
                  const std::function<bool()>& read_available, LoggerResult* result) {
  const StopReason stopped = session->reason();
  if (stopped != StopReason::kSamples && stopped != StopReason::kDuration &&
      stopped != StopReason::kCoverage && stopped != StopReason::kSignal) {
    return true;
  }
  session->await_device();
  splitter->feed(unread.data(), unread.size(), [&](std::string_view line, bool too_long) {
    session->on_line(line, too_long, session->elapsed());
  });
  result->device_end_sample = session->counts().samples;
  const bool alive = await_device_answers(
      port_fd, options, read_available, [session] { session->publish(); },
      session->device(), result);
  session->end_await();
  return alive;
}

}  // namespace

LoggerResult run_logger(int port_fd, int wake_fd,
                        const volatile std::sig_atomic_t* signal_received,
                        const LoggerOptions& options, CsvWriter* csv, Monitor* monitor) {
  Session session(options, port_fd, csv, monitor);
  LineSplitter splitter;
  LoggerResult result;
  std::vector<char> buffer(1 << 16);
  bool port_done = false;  // EOF, EIO or hang-up: nothing more will come

  std::string unread;  // bytes after the line that reached --samples
  // Reads what the port holds now and processes every complete line. Returns false
  // when the port is finished.
  auto read_available = [&]() {
    for (;;) {
      const ssize_t n = read(port_fd, buffer.data(), buffer.size());
      if (n > 0) {
        session.counts().bytes += n;
        const double time_s = session.elapsed();
        const std::size_t used = splitter.feed(
            buffer.data(), static_cast<std::size_t>(n),
            [&](std::string_view line, bool too_long) {
              session.on_line(line, too_long, time_s);
            },
            session.stop_flag());
        session.publish();
        if (session.stop()) {
          // --samples: the rest is not logged (--device-fit reads it for the device).
          unread.assign(buffer.data() + used, static_cast<std::size_t>(n) - used);
          return true;
        }
        if (static_cast<std::size_t>(n) < buffer.size()) return true;
        continue;
      }
      if (n == 0) {
        result.message = "device hung up (end of file)";
        return false;
      }
      if (errno == EINTR) continue;
      if (errno == EAGAIN || errno == EWOULDBLOCK) return true;
      if (errno == EIO) {
        result.message = "device hung up (I/O error: unplugged?)";
      } else {
        result.message = std::string("read error: ") + std::strerror(errno);
        session.request_stop(StopReason::kReadError);
      }
      return false;
    }
  };

  while (!session.stop()) {
    if (*signal_received != 0) {
      // What already arrived is part of the recording: drain it first.
      if (!read_available()) port_done = true;
      session.request_stop(StopReason::kSignal);
      break;
    }
    if (monitor != nullptr && monitor->coverage_reached()) {
      session.request_stop(StopReason::kCoverage);
      break;
    }
    double timeout_s = options.poll_period_s;
    if (options.duration_s > 0.0) {
      const double left = options.duration_s - session.elapsed();
      if (left <= 0.0) {
        session.request_stop(StopReason::kDuration);
        break;
      }
      timeout_s = std::min(timeout_s, left);
    }
    pollfd fds[2] = {{port_fd, POLLIN, 0}, {wake_fd, POLLIN, 0}};
    const int ready =
        poll(fds, wake_fd >= 0 ? 2 : 1, static_cast<int>(timeout_s * 1000.0) + 1);
    if (ready < 0 && errno != EINTR) {
      result.message = std::string("poll failed: ") + std::strerror(errno);
      session.request_stop(StopReason::kReadError);
      break;
    }
    if (wake_fd >= 0 && (fds[1].revents & POLLIN)) {
      char drain[64];
      while (read(wake_fd, drain, sizeof drain) > 0) {
      }
    }
    if (ready > 0 && (fds[0].revents & (POLLIN | POLLHUP | POLLERR))) {
      if (!read_available()) {
        if (!session.stop() && options.reopen) {  // a hang-up, not a read error
          if (reconnect(result.message, wake_fd, signal_received, options, &session,
                        &splitter, &port_fd)) {
            result.message.clear();  // the hang-up is a comment in the CSV now
            continue;
          }
          break;  // a signal or --duration while waiting
        }
        port_done = true;
        session.request_stop(StopReason::kHangUp);
        break;
      }
    }
    if (csv->failed()) {
      session.request_stop(StopReason::kWriteError);
      break;
    }
    session.publish();
  }
  if (options.device_fit && !port_done &&
      !device_phase(port_fd, options, &splitter, unread, &session, read_available,
                    &result)) {
    port_done = true;
  }
  session.close_gap();
  if (port_done) {
    // The device went away in the middle of a line. (A stop we chose, a signal or a
    // limit, cuts no line on the wire: an unfinished one then is simply not logged.)
    session.on_unterminated(splitter.pending(), splitter.pending_bytes());
  }
  session.finish(&result);
  return result;
}

}  // namespace magcal::logger
