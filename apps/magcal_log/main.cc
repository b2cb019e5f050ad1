// magcal_log: log a magnetometer from a serial port to a CSV that magcal_fit reads.
//
//   magcal_log --port /dev/ttyACM0 --baud 115200 -o data.csv
//   magcal_log -p /dev/ttyACM0 -o data.csv --until-coverage 90 --fit
//
// Exit codes (the first that applies; README "magcal_log"):
//   1  an output could not be created or written, or exists without --force (the
//      message says which file)
//   2  the port could not be opened: missing, in use, no permission, not a serial port
//   3  bad usage: a bad flag value, an unsupported baud rate, two outputs on one file
//   5  --fit was asked for and the fit failed or was refused (the CSV is complete);
//      before 4, since a script asking for --fit must learn that it has no calibration
//   4  the device hung up (EOF, EIO: unplugged?) or a read failed; every complete line
//      received before that is in the CSV
//   6  no sample was received
//   0  stopped by --samples, --duration, --until-coverage, Ctrl-C, SIGTERM or SIGHUP
#include <fcntl.h>
#include <pthread.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "field_arg.h"
#include "logger.h"
#include "magcal/fit.h"
#include "magcal/json.h"
#include "magcal/version.h"
#include "monitor.h"
#include "same_file.h"
#include "serial_port.h"

namespace {

using magcal::logger::StopReason;

constexpr int kExitOk = 0;
constexpr int kExitOutputError = 1;
constexpr int kExitPortError = 2;
constexpr int kExitUsage = 3;
constexpr int kExitHangUp = 4;
constexpr int kExitFitFailed = 5;
constexpr int kExitNoSamples = 6;

volatile sig_atomic_t g_signal = 0;
int g_wake_write_fd = -1;

void on_signal(int signal_number) {
  g_signal = signal_number;
  const char byte = 's';
  [[maybe_unused]] const ssize_t n = write(g_wake_write_fd, &byte, 1);
}

struct Flags {
  std::string port;
  int baud = 115200;
  std::string output;
  bool force = false;
  std::int64_t samples = 0;
  double duration_s = 0.0;
  double until_coverage = 0.0;
  bool fit = false;
  std::string fit_output;
  std::string field;
  std::string units;
  bool verbose = false;
  std::string status = "auto";
  std::string summary_json;
};

std::string utc_now() {
  const std::time_t now = std::time(nullptr);
  std::tm utc{};
  gmtime_r(&now, &utc);
  char text[32];
  std::strftime(text, sizeof text, "%Y-%m-%dT%H:%M:%SZ", &utc);
  return text;
}

int usage_error(const std::string& message) {
  std::fprintf(stderr, "magcal_log: %s\nRun with --help for more information.\n",
               message.c_str());
  return kExitUsage;
}

bool exists(const std::string& path) {
  std::error_code ec;
  return std::filesystem::exists(std::filesystem::symlink_status(path, ec));
}

std::string folder_of(const std::string& path) {
  const std::size_t slash = path.rfind('/');
  return slash == std::string::npos ? "" : path.substr(0, slash + 1);
}

// Writes text to a new file (or replaces it with force).
bool write_new_file(const std::string& path, const std::string& text, bool force,
                    std::string* error) {
  const int fd = open(path.c_str(),
                      O_WRONLY | O_CREAT | O_CLOEXEC | (force ? O_TRUNC : O_EXCL), 0644);
  if (fd < 0) {
    *error = errno == EEXIST ? path + " exists; use --force to overwrite it"
                             : "cannot create " + path + ": " + std::strerror(errno);
    return false;
  }
  std::size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = write(fd, text.data() + done, text.size() - done);
    if (n <= 0) {
      *error = "writing " + path + " failed: " + std::strerror(errno);
      close(fd);
      return false;
    }
    done += static_cast<std::size_t>(n);
  }
  if (fsync(fd) != 0 || close(fd) != 0) {
    *error = "writing " + path + " failed: " + std::strerror(errno);
    return false;
  }
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "magcal_log: log a magnetometer from a serial port to a CSV that magcal_fit "
      "reads.\n"
      "Lines: 'x,y,z', '$MAG,<seq>,x,y,z*HH' (checksummed), '# message' (see "
      "docs/protocol.md).\nExit codes: 0 stopped as asked, 1 output error, 2 port error, "
      "3 usage, 5 fit failed, 4 device hung up, 6 no samples (the first that "
      "applies)."};
  app.set_version_flag("--version", std::string("magcal_log ") + MAGCAL_VERSION_STRING);
  Flags flags;
  app.add_option("-p,--port", flags.port, "Serial port, e.g. /dev/ttyACM0")->required();
  app.add_option("-b,--baud", flags.baud, "Baud rate, 9600 to 921600")
      ->capture_default_str();
  app.add_option("-o,--output", flags.output, "CSV file to create")->required();
  app.add_flag("--force", flags.force, "Overwrite the CSV (and cal.json) if they exist");
  // Ranges are checked after parsing, for messages that say what is allowed.
  app.add_option("-n,--samples", flags.samples, "Stop after this many samples (>= 1)");
  app.add_option("--duration", flags.duration_s, "Stop after this many seconds (> 0)");
  app.add_option("--until-coverage", flags.until_coverage,
                 "Stop once the samples cover this % of the sphere (1 to 100)");
  app.add_flag("--fit", flags.fit, "Fit at the end and write cal.json next to the CSV");
  app.add_option(
      "--fit-output", flags.fit_output,
      "Where --fit writes the calibration (default: cal.json next to the CSV)");
  app.add_option("--field", flags.field,
                 "Local field strength for --fit with optional units, as magcal_fit "
                 "--field (e.g. 48.5uT); default: the data's mean |m|");
  app.add_option("--units", flags.units,
                 "Units of the device's values, for the CSV header (e.g. uT); default "
                 "unknown");
  app.add_flag("-v,--verbose", flags.verbose, "Show every bad line and sequence gap");
  app.add_option("--status", flags.status,
                 "Status on stderr: auto (a live line on a terminal, else a plain line "
                 "every 5 s), tty, plain or none")
      ->check(CLI::IsMember({"auto", "tty", "plain", "none"}))
      ->capture_default_str();
  app.add_option("--summary-json", flags.summary_json,
                 "Also write the final counts as JSON to this file");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& error) {
    if (error.get_exit_code() == 0) return app.exit(error);  // --help, --version
    return usage_error(error.what());
  }
  if (app.count("--samples") > 0 && flags.samples < 1) {
    return usage_error("--samples: expected a whole number of samples >= 1, got " +
                       std::to_string(flags.samples));
  }
  if (app.count("--duration") > 0 &&
      !(std::isfinite(flags.duration_s) && flags.duration_s > 0.0)) {
    return usage_error("--duration: expected a number of seconds > 0, got " +
                       app["--duration"]->as<std::string>());
  }
  if (app.count("--until-coverage") > 0 &&
      !(flags.until_coverage >= 1.0 && flags.until_coverage <= 100.0)) {
    return usage_error("--until-coverage: expected a percentage from 1 to 100, got " +
                       app["--until-coverage"]->as<std::string>());
  }
  if (!magcal::logger::is_supported_baud_rate(flags.baud)) {
    std::string rates;
    for (const int rate : magcal::logger::supported_baud_rates()) {
      rates += (rates.empty() ? "" : ", ") + std::to_string(rate);
    }
    return usage_error("baud rate " + std::to_string(flags.baud) +
                       " is not supported; use one of " + rates);
  }
  if (!flags.units.empty() &&
      flags.units.find_first_of(",;\t \"\r\n") != std::string::npos) {
    return usage_error("--units '" + flags.units + "' must be a single word, e.g. uT");
  }
  if (!flags.fit_output.empty() && !flags.fit) {
    return usage_error("--fit-output needs --fit");
  }
  if (flags.fit && flags.fit_output.empty()) {
    flags.fit_output = folder_of(flags.output) + "cal.json";
  }
  // Refused before the port is opened: with --force the later file would replace the
  // recording.
  if (flags.fit && magcal_apps::same_file(flags.fit_output, flags.output)) {
    return usage_error("the fit output " + flags.fit_output + " is the CSV " +
                       flags.output +
                       "; give -o another name or --fit-output another file");
  }
  if (!flags.summary_json.empty() &&
      magcal_apps::same_file(flags.summary_json, flags.output)) {
    return usage_error("--summary-json " + flags.summary_json + " is the CSV " +
                       flags.output + "; give it another file");
  }
  if (!flags.summary_json.empty() && flags.fit &&
      magcal_apps::same_file(flags.summary_json, flags.fit_output)) {
    return usage_error("--summary-json " + flags.summary_json + " is the fit output " +
                       flags.fit_output + "; give it another file");
  }
  magcal::FitOptions fit_options;
  std::string field_units;
  if (!flags.field.empty()) {
    double value = 0.0;
    if (!magcal_apps::parse_field(flags.field, &value, &field_units)) {
      return usage_error(magcal_apps::field_error(flags.field));
    }
    fit_options.field_strength = value;
  }
  std::string error;
  if (!fit_options.Validate(&error)) return usage_error(error);

  magcal::logger::SerialPort port;
  const magcal::logger::PortStatus port_status =
      port.open(flags.port, flags.baud, &error);
  if (port_status != magcal::logger::PortStatus::kOk) {
    std::fprintf(stderr, "magcal_log: %s\n", error.c_str());
    return port_status == magcal::logger::PortStatus::kUnsupportedBaud ? kExitUsage
                                                                       : kExitPortError;
  }
  // Checked before the CSV is created and the session starts, so that a fit is never
  // computed only to be discarded; write_new_file() still refuses (O_EXCL) if the file
  // appears during the session.
  if (flags.fit && !flags.force && exists(flags.fit_output)) {
    std::fprintf(stderr, "magcal_log: %s exists; use --force to overwrite it\n",
                 flags.fit_output.c_str());
    return kExitOutputError;
  }
  magcal::logger::CsvWriter csv;
  if (!csv.open(flags.output, flags.force, &error)) {
    std::fprintf(stderr, "magcal_log: %s\n", error.c_str());
    return kExitOutputError;
  }
  csv.set_units(flags.units);
  csv.write_comment(std::string("magcal_log ") + MAGCAL_VERSION_STRING + ": " +
                    flags.port + " at " + std::to_string(flags.baud) + " baud, started " +
                    utc_now());

  // Signals wake the reading loop through a pipe; the monitor thread never sees them.
  int wake[2];
  if (pipe2(wake, O_NONBLOCK | O_CLOEXEC) != 0) {
    std::fprintf(stderr, "magcal_log: pipe: %s\n", std::strerror(errno));
    return kExitOutputError;
  }
  g_wake_write_fd = wake[1];
  struct sigaction action {};
  action.sa_handler = on_signal;
  sigemptyset(&action.sa_mask);
  action.sa_flags = SA_RESETHAND;  // a second Ctrl-C kills at once
  for (const int signal_number : {SIGINT, SIGTERM, SIGHUP}) {
    sigaction(signal_number, &action, nullptr);
  }
  signal(SIGPIPE, SIG_IGN);

  magcal::logger::MonitorOptions monitor_options;
  const bool tty = isatty(STDERR_FILENO) != 0;
  if (flags.status == "tty" || (flags.status == "auto" && tty)) {
    monitor_options.style = magcal::logger::StatusStyle::kTty;
  } else if (flags.status == "none") {
    monitor_options.style = magcal::logger::StatusStyle::kNone;
  } else {
    monitor_options.style = magcal::logger::StatusStyle::kPlain;
  }
  monitor_options.until_coverage_percent = flags.until_coverage;
  monitor_options.fit = fit_options;
  monitor_options.fit.max_heading_error_deg = 1e9;  // live figures: show, never refuse
  monitor_options.units = flags.units;
  monitor_options.wake_fd = wake[1];
  magcal::logger::Monitor monitor(monitor_options);
  {
    sigset_t blocked;
    sigemptyset(&blocked);
    for (const int signal_number : {SIGINT, SIGTERM, SIGHUP}) {
      sigaddset(&blocked, signal_number);
    }
    pthread_sigmask(SIG_BLOCK, &blocked, nullptr);
    monitor.start();  // inherits the blocked mask
    pthread_sigmask(SIG_UNBLOCK, &blocked, nullptr);
  }
  std::fprintf(stderr, "magcal_log: logging %s at %d baud to %s (Ctrl-C to stop)\n",
               flags.port.c_str(), flags.baud, flags.output.c_str());

  magcal::logger::LoggerOptions logger_options;
  logger_options.max_samples = flags.samples;
  logger_options.duration_s = flags.duration_s;
  logger_options.verbose = flags.verbose;
  const magcal::logger::LoggerResult result = magcal::logger::run_logger(
      port.fd(), wake[0], &g_signal, logger_options, &csv, &monitor);
  monitor.stop();
  port.close();

  int exit_code = kExitOk;
  std::string close_error;
  if (!csv.close(&close_error)) {
    std::fprintf(stderr, "magcal_log: %s\n", close_error.c_str());
    exit_code = kExitOutputError;
  }

  // Summary.
  const magcal::logger::LineCounts& counts = result.counts;
  const Eigen::Matrix3Xd raw = monitor.samples();
  const double rate_hz = result.elapsed_s > 0.0
                             ? static_cast<double>(counts.samples) / result.elapsed_s
                             : 0.0;
  std::optional<magcal::FitSummary> summary;
  if (flags.fit && raw.cols() > 0) {
    summary = magcal::fit(raw, fit_options);
    summary->calibration.raw_units = flags.units;
    summary->calibration.field_units = flags.field.empty() ? flags.units : field_units;
  }
  const magcal::Calibration* calibration =
      summary.has_value() && summary->ok() ? &summary->calibration : nullptr;
  const magcal::Coverage coverage =
      magcal::logger::Monitor::coverage_of(raw, calibration, monitor_options.coverage);

  std::string stop_text =
      result.message.empty() ? to_string(result.reason) : result.message;
  if (result.reason == StopReason::kSignal) {
    stop_text += std::string(" (") + strsignal(g_signal) + ")";
  }
  std::fprintf(
      stderr,
      "magcal_log: %lld samples in %.1f s (%.1f Hz) to %s; stopped: %s\n"
      "  lines %lld: bad %lld (%s), device messages %lld, empty %lld\n",
      static_cast<long long>(counts.samples), result.elapsed_s, rate_hz,
      flags.output.c_str(), stop_text.c_str(), static_cast<long long>(counts.lines),
      static_cast<long long>(counts.bad_total()), counts.bad_text().c_str(),
      static_cast<long long>(counts.messages), static_cast<long long>(counts.empty));
  if (counts.seq_missing > 0 || counts.seq_restarts > 0) {
    std::fprintf(
        stderr,
        "  sequence: %lld sample%s missing in %lld gap%s (dropped or corrupted on the "
        "wire)%s\n",
        static_cast<long long>(counts.seq_missing), counts.seq_missing == 1 ? "" : "s",
        static_cast<long long>(counts.seq_gaps), counts.seq_gaps == 1 ? "" : "s",
        counts.seq_restarts > 0
            ? (", " + std::to_string(counts.seq_restarts) + " restarts").c_str()
            : "");
  } else {
    std::fprintf(stderr, "  sequence: no samples missing\n");
  }
  std::fprintf(stderr, "  coverage %.0f %% of the sphere%s%s\n",
               100.0 * coverage.fraction, coverage.hints.empty() ? "" : "; ",
               coverage.hints.empty() ? "" : coverage.hints.front().c_str());

  if (exit_code == kExitOk &&
      (result.reason == StopReason::kHangUp || result.reason == StopReason::kReadError)) {
    exit_code = kExitHangUp;
  }
  if (result.reason == StopReason::kWriteError) exit_code = kExitOutputError;
  if (exit_code == kExitOk && counts.samples == 0) {
    std::fprintf(stderr,
                 "magcal_log: no sample received; check the port and baud rate\n");
    exit_code = kExitNoSamples;
  }
  if (flags.fit && raw.cols() > 0) {
    std::fprintf(stderr, "%s\n", summary->BriefReport().c_str());
    if (summary->ok()) {
      if (write_new_file(flags.fit_output,
                         magcal::to_json(summary->calibration, &*summary, nullptr),
                         flags.force, &error)) {
        std::fprintf(stderr, "magcal_log: wrote %s\n", flags.fit_output.c_str());
      } else {
        std::fprintf(stderr, "magcal_log: %s\n", error.c_str());
        if (exit_code == kExitOk || exit_code == kExitHangUp)
          exit_code = kExitOutputError;
      }
    } else {
      std::fprintf(stderr, "magcal_log: fit %s: %s; no calibration written\n",
                   to_string(summary->status), summary->message.c_str());
      // Over a hang-up (4): the CSV is safe either way, but a script that asked for
      // --fit must learn that there is no calibration.
      if (exit_code == kExitOk || exit_code == kExitHangUp) exit_code = kExitFitFailed;
    }
  }

  if (!flags.summary_json.empty()) {
    nlohmann::json json;
    json["output"] = flags.output;
    json["samples"] = counts.samples;
    json["lines"] = counts.lines;
    json["bytes"] = counts.bytes;
    json["messages"] = counts.messages;
    json["empty"] = counts.empty;
    json["bad_total"] = counts.bad_total();
    nlohmann::json bad = nlohmann::json::object();
    for (int i = 0; i < static_cast<int>(magcal::logger::BadReason::kCount); ++i) {
      bad[to_string(static_cast<magcal::logger::BadReason>(i))] = counts.bad[i];
    }
    json["bad"] = bad;
    json["seq_missing"] = counts.seq_missing;
    json["seq_gaps"] = counts.seq_gaps;
    json["seq_restarts"] = counts.seq_restarts;
    json["elapsed_s"] = result.elapsed_s;
    json["rate_hz"] = rate_hz;
    json["stop"] = to_string(result.reason);
    json["stop_message"] = result.message;
    json["coverage_percent"] = 100.0 * coverage.fraction;
    if (summary.has_value()) {
      json["fit"] = {
          {"status", to_string(summary->status)},
          {"rms_after", summary->rms_after},
          {"predicted_heading_error_deg", summary->predicted_heading_error_deg}};
    }
    json["exit_code"] = exit_code;
    std::ofstream out(flags.summary_json);
    out << json.dump(2) << "\n";
    if (!out) {
      std::fprintf(stderr, "magcal_log: cannot write %s\n", flags.summary_json.c_str());
      if (exit_code == kExitOk) exit_code = kExitOutputError;
    }
  }
  return exit_code;
}
