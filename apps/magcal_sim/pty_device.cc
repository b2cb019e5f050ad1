#include "pty_device.h"

#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <random>

#include "cli.h"
#include "device_calibration.h"
#include "device_model.h"
#include "output_file.h"
#include "pty_port.h"
#include "stop_signals.h"

namespace magcal::sim {
namespace {

using Clock = PtyPort::Clock;

double seconds(Clock::duration duration) {
  return std::chrono::duration<double>(duration).count();
}

bool stopped() { return magcal_apps::StopSignals::received() != 0; }

// The device: when each sample and fault is due, the keys, the record. What it sends is
// the DeviceModel's; how, the PtyPort's.
class Device {
 public:
  Device(const PtyOptions& options, PtyReport* report)
      : options_(options),
        report_(report),
        model_(options.simulation, options.protocol, options.first_seq),
        pty_(&signals_) {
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
  }

  bool open(std::FILE* path_out, std::string* error) {
    if (!signals_.install(error)) return false;
    if (!pty_.open(options_.wait_for_reader, error)) return false;
    if (!options_.record_path.empty()) {
      const int fd =
          magcal_apps::create_recording(options_.record_path, options_.force, error);
      if (fd < 0) return false;
      record_ = fdopen(fd, "w");
      std::fputs(model_.record_header().c_str(), record_);
    }
    if (options_.keys) open_keys();
    pty_.set_keys(&keys_fd_, [this] { read_keys(); });
    pty_.set_input_handler(
        [this](const char* bytes, std::size_t size) { on_input(bytes, size); });
    std::fprintf(path_out, "%s\n", pty_.path().c_str());
    std::fflush(path_out);
    // The first line on stdout is the path alone, for scripts; the words are for people.
    magcal_apps::print_message(
        (options_.wait_for_reader ? "waiting for a reader on " : "streaming on ") +
        pty_.path() + (options_.keys ? " (q quits)" : ""));
    return true;
  }

  int run(std::string* error) {
    const auto begin = Clock::now();
    if (options_.wait_for_reader && !pty_.wait_for_reader()) {
      report_->message = "stopped before a reader opened " + pty_.path();
      report_->elapsed_s = seconds(Clock::now() - begin);
      return 0;
    }
    stream();
    if (!hung_up_ && !stopped() && options_.hang_up_at_end) hang_up();
    if (!hung_up_ && !stopped()) {
      report_->message = "sent every sample; idle until stopped (Ctrl-C)";
      while (!stopped()) {
        pty_.wait_until(Clock::now() + std::chrono::hours(1));
      }
    }
    if (stopped()) {
      report_->message =
          std::string("stopped by ") + strsignal(magcal_apps::StopSignals::received());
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
  // Sends the samples at their slots (start + index / rate), each preceded by the faults
  // due then: scheduled, keyed and random. Returns at the end, a hang-up or a stop.
  void stream() {
    start_ = Clock::now();
    while (!stopped() && !hung_up_) {
      const std::int64_t index = model_.index();
      const bool more_samples = options_.samples == 0 || index < options_.samples;
      if (!more_samples && pending_.count(index) == 0 && keyed_.empty()) break;
      const auto due = start_ + std::chrono::duration_cast<Clock::duration>(
                                    std::chrono::duration<double>(
                                        static_cast<double>(index) / options_.rate_hz));
      if (!pty_.wait_until(due)) break;
      bool consumed = false;
      for (const FaultKind kind : faults_due(more_samples)) {
        if (hung_up_ || stopped()) break;
        if (!consumes_sample(kind)) {
          inject(kind);
        } else if (!consumed && (more_samples || kind == FaultKind::kHangUp)) {
          inject(kind);
          consumed = true;
        } else if (more_samples) {
          pending_.emplace(index + 1, kind);  // one consuming fault per sample
        }
      }
      if (hung_up_ || stopped() || !more_samples || consumed) continue;
      send_sample();
      next_sample();
    }
  }

  // The faults due before the current sample: scheduled, then keyed, then a random one.
  std::vector<FaultKind> faults_due(bool more_samples) {
    const std::int64_t index = model_.index();
    std::vector<FaultKind> now;
    for (auto it = pending_.find(index); it != pending_.end() && it->first == index;
         it = pending_.erase(it)) {
      now.push_back(it->second);
    }
    now.insert(now.end(), keyed_.begin(), keyed_.end());
    keyed_.clear();
    std::uniform_real_distribution<double> uniform(0.0, 1.0);
    if (more_samples && options_.fault_rate > 0.0 &&
        uniform(model_.random()) < options_.fault_rate) {
      std::uniform_int_distribution<int> random_kind(
          0, static_cast<int>(FaultKind::kHangUp) - 1);
      FaultKind kind;
      do {
        kind = static_cast<FaultKind>(random_kind(model_.random()));
      } while (kind == FaultKind::kChecksum && options_.protocol == LineProtocol::kPlain);
      now.push_back(kind);
    }
    return now;
  }

  // Fault keys on stdin, in no-echo, character-at-a-time mode when it is a terminal.
  void open_keys() {
    keys_fd_ = STDIN_FILENO;
    if (isatty(STDIN_FILENO) && tcgetattr(STDIN_FILENO, &stdin_saved_) == 0) {
      termios keys = stdin_saved_;
      keys.c_lflag &= ~static_cast<tcflag_t>(ICANON | ECHO);
      keys.c_cc[VMIN] = 1;
      keys.c_cc[VTIME] = 0;
      stdin_raw_ = tcsetattr(STDIN_FILENO, TCSANOW, &keys) == 0;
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
        magcal_apps::StopSignals::request(SIGINT);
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

  bool write(const std::string& bytes) {
    return pty_.write_all(bytes, options_.drop_when_full, &report_->writes);
  }

  void next_sample() {
    model_.next_sample();
    report_->samples_consumed = model_.index();
  }

  void send_sample() {
    // Protocol 3: the accelerometer and gyroscope first, as the firmware sends them.
    std::string inertial = model_.inertial_line();
    if (!inertial.empty() && !write(inertial)) inertial.clear();
    const std::string line = model_.sample_line();
    if (!write(line)) return;
    ++report_->samples_sent;
    if (record_ != nullptr)
      std::fputs(model_.record_row(line, inertial).c_str(), record_);
    std::string answer;  // a calibration run's progress line, when one is due
    calibration_.sample(model_.last_sample(), now_ms(), &answer);
    if (!answer.empty()) write(answer);
  }

  // The reader's bytes: the on-device calibration's commands (device_calibration.h).
  void on_input(const char* bytes, std::size_t size) {
    for (std::size_t i = 0; i < size; ++i) {
      std::string answer;
      calibration_.command(bytes[i], now_ms(), &answer);
      if (!answer.empty()) write(answer);
    }
  }

  std::uint32_t now_ms() const {
    return static_cast<std::uint32_t>(
        std::chrono::duration_cast<std::chrono::milliseconds>(Clock::now() - start_)
            .count());
  }

  void inject(FaultKind kind) {
    const std::int64_t number = ++report_->faults[static_cast<int>(kind)];
    const std::string bytes = model_.fault_bytes(kind, number);
    if (!bytes.empty()) write(bytes);
    if (consumes_sample(kind) && kind != FaultKind::kHangUp) next_sample();
    if (kind == FaultKind::kHangUp) hang_up();
  }

  void hang_up() {
    const int unread = pty_.hang_up(options_.drain_timeout_s);
    if (unread >= 0) {
      report_->message = "hung up with " + std::to_string(unread) +
                         " bytes unread (the reader did not take them in time)";
    }
    hung_up_ = true;
  }

  const PtyOptions& options_;
  PtyReport* report_;
  DeviceModel model_;
  magcal_apps::StopSignals signals_;
  PtyPort pty_;
  int keys_fd_ = -1;
  bool stdin_raw_ = false;
  termios stdin_saved_{};
  std::FILE* record_ = nullptr;
  Clock::time_point start_;
  std::multimap<std::int64_t, FaultKind> pending_;
  std::vector<FaultKind> keyed_;
  bool hung_up_ = false;
  DeviceCalibration calibration_;
};

}  // namespace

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
