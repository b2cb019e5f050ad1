#include "pty_device.h"

#include <fcntl.h>
#include <poll.h>
#include <pty.h>
#include <signal.h>
#include <sys/inotify.h>
#include <sys/ioctl.h>
#include <termios.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <map>
#include <random>

#include "magcal/protocol.h"

namespace magcal::sim {
namespace {

using Clock = std::chrono::steady_clock;

volatile sig_atomic_t g_stop_signal = 0;
int g_stop_write_fd = -1;

void on_stop_signal(int signal_number) {
  g_stop_signal = signal_number;
  const char byte = 's';
  [[maybe_unused]] const ssize_t n = write(g_stop_write_fd, &byte, 1);
}

bool consumes_sample(FaultKind kind) {
  return kind == FaultKind::kChecksum || kind == FaultKind::kDrop ||
         kind == FaultKind::kPartial || kind == FaultKind::kValue ||
         kind == FaultKind::kHangUp;
}

double seconds(Clock::duration duration) {
  return std::chrono::duration<double>(duration).count();
}

class Device {
 public:
  Device(const PtyOptions& options, PtyReport* report)
      : options_(options), report_(report), random_(options.simulation.seed ^ 0x5eedULL) {
    seq_ = options.first_seq;
    for (const ScheduledFault& fault : options.faults) {
      for (int i = 0; i < fault.count; ++i) {
        // Consuming faults hit consecutive samples; the others come as a burst.
        pending_.emplace(consumes_sample(fault.kind) ? fault.at + i : fault.at,
                         fault.kind);
      }
    }
  }

  ~Device() {
    if (stdin_raw_) tcsetattr(STDIN_FILENO, TCSANOW, &stdin_saved_);
    if (record_ != nullptr) std::fclose(record_);
    for (const int fd : {master_, slave_, inotify_, stop_pipe_[0], stop_pipe_[1]}) {
      if (fd >= 0) close(fd);
    }
    g_stop_write_fd = -1;
  }

  bool open(std::FILE* path_out, std::string* error) {
    if (pipe2(stop_pipe_, O_NONBLOCK | O_CLOEXEC) != 0) return fail("pipe", error);
    g_stop_write_fd = stop_pipe_[1];
    g_stop_signal = 0;
    struct sigaction action {};
    action.sa_handler = on_stop_signal;
    sigemptyset(&action.sa_mask);
    action.sa_flags = SA_RESETHAND;
    for (const int signal_number : {SIGINT, SIGTERM, SIGHUP}) {
      sigaction(signal_number, &action, nullptr);
    }
    signal(SIGPIPE, SIG_IGN);

    if (openpty(&master_, &slave_, nullptr, nullptr, nullptr) != 0) {
      return fail("openpty", error);
    }
    // Raw from the start, so that nothing sent before the reader configures the port is
    // echoed or translated. The settings stay with the pty across opens.
    termios settings{};
    tcgetattr(slave_, &settings);
    cfmakeraw(&settings);
    settings.c_cflag |= CLOCAL | CREAD;
    tcsetattr(slave_, TCSANOW, &settings);
    fcntl(master_, F_SETFL, fcntl(master_, F_GETFL) | O_NONBLOCK);
    fcntl(master_, F_SETFD, FD_CLOEXEC);
    fcntl(slave_, F_SETFD, FD_CLOEXEC);
    const char* name = ttyname(slave_);
    if (name == nullptr) return fail("ttyname", error);
    path_ = name;

    if (options_.wait_for_reader) {
      inotify_ = inotify_init1(IN_NONBLOCK | IN_CLOEXEC);
      if (inotify_ < 0 || inotify_add_watch(inotify_, name, IN_OPEN) < 0) {
        return fail("inotify on " + path_, error);
      }
    }
    if (!options_.record_path.empty()) {
      const int fd = ::open(
          options_.record_path.c_str(),
          O_WRONLY | O_CREAT | O_CLOEXEC | (options_.force ? O_TRUNC : O_EXCL), 0644);
      if (fd < 0) {
        *error =
            errno == EEXIST
                ? options_.record_path + " exists; use --force to overwrite it"
                : "cannot create " + options_.record_path + ": " + std::strerror(errno);
        return false;
      }
      record_ = fdopen(fd, "w");
      std::fputs("seq,x,y,z\n", record_);
    }
    if (options_.keys) {
      keys_fd_ = STDIN_FILENO;
      if (isatty(STDIN_FILENO) && tcgetattr(STDIN_FILENO, &stdin_saved_) == 0) {
        termios keys = stdin_saved_;
        keys.c_lflag &= ~static_cast<tcflag_t>(ICANON | ECHO);
        keys.c_cc[VMIN] = 1;
        keys.c_cc[VTIME] = 0;
        stdin_raw_ = tcsetattr(STDIN_FILENO, TCSANOW, &keys) == 0;
      }
    }
    std::fprintf(path_out, "%s\n", path_.c_str());
    std::fflush(path_out);
    return true;
  }

  int run(std::string* error) {
    const auto begin = Clock::now();
    if (options_.wait_for_reader && !wait_for_reader()) {
      report_->message = "stopped before a reader opened " + path_;
      report_->elapsed_s = seconds(Clock::now() - begin);
      return 0;
    }
    start_ = Clock::now();
    std::uniform_real_distribution<double> uniform(0.0, 1.0);
    std::uniform_int_distribution<int> random_kind(
        0, static_cast<int>(FaultKind::kHangUp) - 1);
    while (!stopped() && !hung_up_) {
      const bool more_samples = options_.samples == 0 || index_ < options_.samples;
      if (!more_samples && pending_.count(index_) == 0 && keyed_.empty()) break;
      // The sample's slot: start + index / rate.
      const auto due = start_ + std::chrono::duration_cast<Clock::duration>(
                                    std::chrono::duration<double>(
                                        static_cast<double>(index_) / options_.rate_hz));
      if (!wait_until(due)) break;

      std::vector<FaultKind> now;
      for (auto it = pending_.find(index_); it != pending_.end() && it->first == index_;
           it = pending_.erase(it)) {
        now.push_back(it->second);
      }
      now.insert(now.end(), keyed_.begin(), keyed_.end());
      keyed_.clear();
      if (more_samples && options_.fault_rate > 0.0 &&
          uniform(random_) < options_.fault_rate) {
        FaultKind kind;
        do {
          kind = static_cast<FaultKind>(random_kind(random_));
        } while (kind == FaultKind::kChecksum &&
                 options_.protocol == LineProtocol::kPlain);
        now.push_back(kind);
      }
      bool consumed = false;
      for (const FaultKind kind : now) {
        if (hung_up_ || stopped()) break;
        if (!consumes_sample(kind)) {
          inject(kind);
        } else if (!consumed && (more_samples || kind == FaultKind::kHangUp)) {
          inject(kind);
          consumed = true;
        } else if (more_samples) {
          pending_.emplace(index_ + 1, kind);  // one consuming fault per sample
        }
      }
      if (hung_up_ || stopped() || !more_samples || consumed) continue;
      send_sample();
      next_sample();
    }
    if (!hung_up_ && !stopped() && options_.hang_up_at_end) hang_up();
    if (!hung_up_ && !stopped()) {
      report_->message = "sent every sample; idle until stopped (Ctrl-C)";
      while (!stopped()) wait_until(Clock::now() + std::chrono::hours(1));
    }
    if (stopped()) {
      report_->message = std::string("stopped by ") + strsignal(g_stop_signal);
    } else if (hung_up_ && report_->message.empty()) {
      report_->message = "hung up";
    }
    if (record_ != nullptr && (std::fflush(record_) != 0 || std::ferror(record_))) {
      *error = "writing " + options_.record_path + " failed";
      return 1;
    }
    report_->hung_up = hung_up_;
    report_->elapsed_s = seconds(Clock::now() - start_);
    return 0;
  }

 private:
  bool fail(const std::string& what, std::string* error) {
    *error = what + ": " + std::strerror(errno);
    return false;
  }

  bool stopped() const { return g_stop_signal != 0; }

  // Waits for an IN_OPEN on the slave by another program; false if stopped first.
  bool wait_for_reader() {
    for (;;) {
      pollfd fds[3] = {
          {stop_pipe_[0], POLLIN, 0}, {inotify_, POLLIN, 0}, {keys_fd_, POLLIN, 0}};
      const int ready = poll(fds, keys_fd_ >= 0 ? 3 : 2, -1);
      if (stopped()) return false;
      if (ready < 0 && errno != EINTR) return false;
      if (fds[2].revents != 0) read_keys();
      if (stopped()) return false;
      if (fds[1].revents & POLLIN) {
        alignas(inotify_event) char events[4096];
        if (read(inotify_, events, sizeof events) > 0) return true;
      }
    }
  }

  // Sleeps until `deadline` while draining the master and reading keys. False if stopped.
  bool wait_until(Clock::time_point deadline) {
    for (;;) {
      if (stopped()) return false;
      const auto now = Clock::now();
      const double left = seconds(deadline - now);
      pollfd fds[3] = {
          {stop_pipe_[0], POLLIN, 0}, {master_, POLLIN, 0}, {keys_fd_, POLLIN, 0}};
      const int timeout_ms = left <= 0.0 ? 0 : static_cast<int>(std::ceil(left * 1000.0));
      const int ready = poll(fds, keys_fd_ >= 0 ? 3 : 2, timeout_ms);
      if (stopped()) return false;
      if (ready > 0) {
        if (fds[1].revents & POLLIN) {
          char discard[4096];  // whatever the reader writes (nothing, with magcal_log)
          while (read(master_, discard, sizeof discard) > 0) {
          }
        }
        if (keys_fd_ >= 0 && fds[2].revents != 0) read_keys();
      }
      if (Clock::now() >= deadline) return true;
    }
  }

  void read_keys() {
    char keys[64];
    const ssize_t n = read(keys_fd_, keys, sizeof keys);
    if (n <= 0) {
      keys_fd_ = -1;  // end of stdin: no more keys
      return;
    }
    for (ssize_t i = 0; i < n; ++i) {
      if (keys[i] == 'q') {
        on_stop_signal(SIGINT);
        return;
      }
      for (int k = 0; k < static_cast<int>(FaultKind::kCount); ++k) {
        const FaultKind kind = static_cast<FaultKind>(k);
        if (keys[i] != fault_key(kind)) continue;
        if (kind == FaultKind::kChecksum && options_.protocol == LineProtocol::kPlain) {
          continue;  // plain lines carry no checksum to break
        }
        keyed_.push_back(kind);
      }
    }
  }

  // Writes all of `bytes`. With drop_when_full, a write that finds the buffer full before
  // its first byte is dropped (returns false); once started, a line is always finished.
  bool write_all(const char* bytes, std::size_t size) {
    std::size_t done = 0;
    while (done < size) {
      const ssize_t n = write(master_, bytes + done, size - done);
      if (n > 0) {
        done += static_cast<std::size_t>(n);
        continue;
      }
      if (n < 0 && errno == EINTR) continue;
      if (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK) return false;
      if (done == 0 && options_.drop_when_full) {
        ++report_->dropped_full;
        return false;
      }
      ++report_->waits_full;
      const auto begin = Clock::now();
      pollfd fds[2] = {{master_, POLLOUT, 0}, {stop_pipe_[0], POLLIN, 0}};
      poll(fds, 2, 1000);
      report_->longest_wait_s =
          std::max(report_->longest_wait_s, seconds(Clock::now() - begin));
      if (stopped()) return false;
    }
    return true;
  }

  // The current sample's formatted line with its "\r\n", and the values as text.
  std::string current_line() {
    if (chunk_.raw.cols() == 0 || chunk_position_ >= chunk_.raw.cols()) {
      SimulationOptions simulation = options_.simulation;
      // Chunks of 10000: memory stays small however long the stream.
      simulation.samples = 10000;
      simulation.seed =
          options_.simulation.seed + static_cast<std::uint64_t>(chunk_count_++);
      chunk_ = simulate(simulation);
      chunk_position_ = 0;
    }
    const float x = static_cast<float>(chunk_.raw(0, chunk_position_));
    const float y = static_cast<float>(chunk_.raw(1, chunk_position_));
    const float z = static_cast<float>(chunk_.raw(2, chunk_position_));
    char line[MAGCAL_PROTOCOL_MAX_FORMATTED + 1];
    const std::size_t n =
        options_.protocol == LineProtocol::kFramed
            ? magcal_protocol_format_framed(line, sizeof line, seq_, x, y, z)
            : magcal_protocol_format_plain(line, sizeof line, x, y, z);
    if (n == 0) {
      // Outside the protocol's range (a huge --offset): send it as the bad value it is.
      return options_.protocol == LineProtocol::kFramed ? "$MAG,0,out-of-range*00\r\n"
                                                        : "out-of-range\r\n";
    }
    return std::string(line, n);
  }

  void next_sample() {
    ++index_;
    ++seq_;
    ++chunk_position_;
    report_->samples_consumed = index_;
  }

  void send_sample() {
    const std::string line = current_line();
    if (!write_all(line.data(), line.size())) return;
    ++report_->samples_sent;
    if (record_ != nullptr) {
      // "seq,x,y,z" as sent: strip "$MAG," and "*HH\r\n", or prefix the index.
      std::string fields;
      if (options_.protocol == LineProtocol::kFramed) {
        fields = line.substr(5, line.size() - 5 - 5);
      } else {
        fields = std::to_string(index_) + "," + line.substr(0, line.size() - 2);
      }
      fields += '\n';
      std::fputs(fields.c_str(), record_);
    }
  }

  void inject(FaultKind kind) {
    ++report_->faults[static_cast<int>(kind)];
    std::string bytes;
    switch (kind) {
      case FaultKind::kGarbage: {
        // The first byte cannot start a number, '#', '$' or blank: garbage for certain.
        std::uniform_int_distribution<int> first(0x80, 0xFF);
        std::uniform_int_distribution<int> any(0x01, 0xFF);
        std::uniform_int_distribution<int> length(5, 60);
        bytes += static_cast<char>(first(random_));
        for (int i = length(random_); i > 1; --i) {
          char c;
          do {
            c = static_cast<char>(any(random_));
          } while (c == '\n');
          bytes += c;
        }
        bytes += '\n';
        break;
      }
      case FaultKind::kLong: {
        std::uniform_int_distribution<int> printable(0x21, 0x7E);
        std::uniform_int_distribution<int> length(150, 400);
        for (int i = length(random_); i > 0; --i)
          bytes += static_cast<char>(printable(random_));
        bytes += "\r\n";
        break;
      }
      case FaultKind::kChecksum: {
        bytes = current_line();
        if (options_.protocol == LineProtocol::kFramed) {
          char& digit = bytes[bytes.size() - 3];  // low hex digit of the checksum
          digit = digit == '0' ? '1' : '0';
        }
        break;
      }
      case FaultKind::kDrop:
        break;
      case FaultKind::kPartial: {
        const std::string line = current_line();
        // A cut anywhere in a frame is detectable; a plain line only before its last
        // value (past that it still parses, with a wrong value).
        const std::size_t limit = options_.protocol == LineProtocol::kFramed
                                      ? line.size() - 3
                                      : line.rfind(',') + 1;
        std::uniform_int_distribution<std::size_t> cut(1,
                                                       std::max<std::size_t>(1, limit));
        bytes = line.substr(0, cut(random_)) + "\r\n";
        break;
      }
      case FaultKind::kValue: {
        const std::string line = current_line();
        if (options_.protocol == LineProtocol::kFramed) {
          // A valid frame whose x is "nan": the checksum matches, the value does not.
          const std::size_t x_begin = line.find(',', 5) + 1;
          const std::size_t x_end = line.find(',', x_begin);
          std::string body = line.substr(1, x_begin - 1) + "nan" +
                             line.substr(x_end, line.find('*') - x_end);
          char hex[3];
          std::snprintf(hex, sizeof hex, "%02X",
                        magcal_protocol_checksum(body.data(), body.size()));
          bytes = "$" + body + "*" + hex + "\r\n";
        } else {
          bytes = "nan" + line.substr(line.find(','));
        }
        break;
      }
      case FaultKind::kMessage:
        bytes = "# magcal_sim: message " +
                std::to_string(report_->faults[static_cast<int>(kind)]) +
                " before sample " + std::to_string(index_) + "\r\n";
        break;
      case FaultKind::kHangUp: {
        const std::string line = current_line();
        bytes = line.substr(0, line.size() / 2);
        break;
      }
      case FaultKind::kCount:
        break;
    }
    if (!bytes.empty()) write_all(bytes.data(), bytes.size());
    if (consumes_sample(kind) && kind != FaultKind::kHangUp) next_sample();
    if (kind == FaultKind::kHangUp) hang_up();
  }

  // Closes the pty once the reader has taken everything: the kernel discards unread
  // input on hang-up. "Taken" = the slave's input queue read empty on every check for
  // 100 ms (data in flight reaches that queue within a scheduler tick).
  void hang_up() {
    const auto deadline =
        Clock::now() + std::chrono::duration_cast<Clock::duration>(
                           std::chrono::duration<double>(options_.drain_timeout_s));
    auto empty_since = Clock::time_point::max();
    while (!stopped()) {
      int queued = 0;
      if (ioctl(slave_, FIONREAD, &queued) != 0) break;
      const auto now = Clock::now();
      if (queued > 0) {
        empty_since = Clock::time_point::max();
      } else if (empty_since == Clock::time_point::max()) {
        empty_since = now;
      } else if (now - empty_since >= std::chrono::milliseconds(100)) {
        break;
      }
      if (now >= deadline) {
        report_->message = "hung up with " + std::to_string(queued) +
                           " bytes unread (the reader did not take them in time)";
        break;
      }
      pollfd fd = {stop_pipe_[0], POLLIN, 0};
      poll(&fd, 1, 5);
    }
    close(master_);
    master_ = -1;
    close(slave_);
    slave_ = -1;
    hung_up_ = true;
  }

  const PtyOptions& options_;
  PtyReport* report_;
  std::mt19937_64 random_;
  int master_ = -1;
  int slave_ = -1;
  int inotify_ = -1;
  int stop_pipe_[2] = {-1, -1};
  int keys_fd_ = -1;
  bool stdin_raw_ = false;
  termios stdin_saved_{};
  std::FILE* record_ = nullptr;
  std::string path_;
  Clock::time_point start_;
  std::int64_t index_ = 0;
  std::uint32_t seq_ = 0;
  std::multimap<std::int64_t, FaultKind> pending_;
  std::vector<FaultKind> keyed_;
  Simulation chunk_;
  Eigen::Index chunk_position_ = 0;
  std::int64_t chunk_count_ = 0;
  bool hung_up_ = false;
};

}  // namespace

const char* to_string(FaultKind kind) {
  switch (kind) {
    case FaultKind::kGarbage:
      return "garbage";
    case FaultKind::kLong:
      return "long";
    case FaultKind::kChecksum:
      return "checksum";
    case FaultKind::kDrop:
      return "drop";
    case FaultKind::kPartial:
      return "partial";
    case FaultKind::kValue:
      return "value";
    case FaultKind::kMessage:
      return "message";
    case FaultKind::kHangUp:
      return "hangup";
    case FaultKind::kCount:
      break;
  }
  return "unknown";
}

char fault_key(FaultKind kind) {
  switch (kind) {
    case FaultKind::kGarbage:
      return 'g';
    case FaultKind::kLong:
      return 'l';
    case FaultKind::kChecksum:
      return 'c';
    case FaultKind::kDrop:
      return 'd';
    case FaultKind::kPartial:
      return 'p';
    case FaultKind::kValue:
      return 'v';
    case FaultKind::kMessage:
      return 'm';
    case FaultKind::kHangUp:
      return 'h';
    case FaultKind::kCount:
      break;
  }
  return '\0';
}

bool parse_fault_kind(const std::string& text, FaultKind* kind) {
  for (int k = 0; k < static_cast<int>(FaultKind::kCount); ++k) {
    if (text == to_string(static_cast<FaultKind>(k))) {
      *kind = static_cast<FaultKind>(k);
      return true;
    }
  }
  return false;
}

bool parse_scheduled_fault(const std::string& text, ScheduledFault* fault,
                           std::string* error) {
  const std::size_t at = text.find('@');
  auto bad = [&](const std::string& why) {
    *error = "--fault '" + text + "': " + why +
             " (expected KIND@INDEX[:COUNT], KIND one of garbage, long, checksum, drop, "
             "partial, value, message, hangup)";
    return false;
  };
  if (at == std::string::npos) return bad("no '@'");
  if (!parse_fault_kind(text.substr(0, at), &fault->kind)) return bad("unknown kind");
  const std::size_t colon = text.find(':', at);
  const std::string index = text.substr(
      at + 1, colon == std::string::npos ? std::string::npos : colon - at - 1);
  char* end = nullptr;
  errno = 0;
  const long long value = std::strtoll(index.c_str(), &end, 10);
  if (index.empty() || *end != '\0' || errno != 0 || value < 0) {
    return bad("INDEX must be a sample number >= 0");
  }
  fault->at = value;
  fault->count = 1;
  if (colon != std::string::npos) {
    const std::string count = text.substr(colon + 1);
    const long parsed = std::strtol(count.c_str(), &end, 10);
    if (count.empty() || *end != '\0' || parsed < 1 || parsed > 1000000) {
      return bad("COUNT must be 1 to 1000000");
    }
    fault->count = static_cast<int>(parsed);
  }
  return true;
}

int run_pty_device(const PtyOptions& options, std::FILE* path_out, PtyReport* report,
                   std::string* error) {
  if (!(options.rate_hz > 0.0) || !std::isfinite(options.rate_hz)) {
    *error = "the rate must be a positive number of samples per second";
    return 1;
  }
  if (options.protocol == LineProtocol::kPlain) {
    for (const ScheduledFault& fault : options.faults) {
      if (fault.kind == FaultKind::kChecksum) {
        *error =
            "a checksum fault needs --protocol framed: plain lines carry no checksum";
        return 1;
      }
    }
  }
  Device device(options, report);
  if (!device.open(path_out, error)) return 1;
  return device.run(error);
}

}  // namespace magcal::sim
