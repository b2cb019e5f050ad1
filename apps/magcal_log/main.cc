// magcal_log: log a magnetometer from a serial port to a CSV that magcal_fit reads.
//
//   magcal_log --port /dev/ttyACM0 --baud 115200 -o data.csv
//   magcal_log -p /dev/ttyACM0 -o data.csv --until-coverage 90 --fit
//   magcal_log -p /dev/ttyACM0 -o data.csv --web 8080   (and open http://127.0.0.1:8080/)
//
// main() is three steps: open_session() (the flags checked, the port opened, the outputs
// checked, the CSV created), record() (the reading loop until a stop) and finish() (the
// summary, the fit, the exit code).
//
// Exit codes (the apps' one table, docs/exit_codes.md), the first that applies:
//   3  bad usage: a bad flag value, an unsupported baud rate, two outputs on one file
//   1  the port could not be opened: missing, in use, no permission, not a serial port
//   5  an output (the CSV, cal.json, the summary) exists without --force, or could not
//      be created or written (the message says which file); --web's port cannot be
//      bound
//   2  --fit was asked for and the fit was refused, or --device-fit and the device
//      refused its fit or did not answer (the CSV is complete); before 4, since a
//      script asking for a fit must learn that it has no calibration
//   4  the device hung up (EOF, EIO: unplugged?) or a read failed; every complete line
//      received before that is in the CSV (with --reconnect a hang-up is waited out)
//   1  no sample was received (wrong port or baud rate?)
//   0  stopped by --samples, --duration, --until-coverage, Ctrl-C, SIGTERM or SIGHUP
#include <arpa/inet.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdio>
#include <memory>
#include <optional>
#include <string>

#include "calibration_output.h"
#include "cli.h"
#include "field_arg.h"
#include "logger.h"
#include "magcal/export.h"
#include "magcal/fit.h"
#include "magcal/json.h"
#include "magcal/solver_logging.h"
#include "magcal/version.h"
#include "monitor.h"
#include "output_file.h"
#include "same_file.h"
#include "serial_port.h"
#include "stop_signals.h"
#include "summary.h"
#include "web_server.h"

namespace {

using magcal::logger::CalibrationOutput;
using magcal::logger::StopReason;
using magcal::logger::WebServer;
using magcal_apps::fail;
using magcal_apps::kExitFitRefused;
using magcal_apps::kExitHangUp;
using magcal_apps::kExitInput;
using magcal_apps::kExitOk;
using magcal_apps::kExitOutput;
using magcal_apps::kExitUsage;
using magcal_apps::usage_error;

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
  int web_port = -1;  // --web; -1 when not given
  std::string web_bind = "127.0.0.1";
  bool device_fit = false;
  bool reconnect = false;
};

// What the flags give the fit: the options, --units and --field's units included.
struct FitConfig {
  magcal::FitOptions options;
};

void add_flags(CLI::App* app, Flags* flags) {
  app->add_option("-p,--port", flags->port, "Serial port, e.g. /dev/ttyACM0")->required();
  app->add_option("-b,--baud", flags->baud, "Baud rate, 9600 to 921600")
      ->capture_default_str();
  app->add_option("-o,--output", flags->output, "CSV file to create")->required();
  app->add_flag("--force", flags->force,
                "Overwrite the CSV (and cal.json, the summary) if they exist");
  // Ranges are checked after parsing, for messages that say what is allowed.
  app->add_option("-n,--samples", flags->samples, "Stop after this many samples (>= 1)");
  app->add_option("--duration", flags->duration_s, "Stop after this many seconds (> 0)");
  app->add_option("--until-coverage", flags->until_coverage,
                  "Stop once the samples cover this % of the sphere (1 to 100)");
  app->add_flag("--fit", flags->fit, "Fit at the end and write cal.json next to the CSV");
  app->add_option(
      "--fit-output", flags->fit_output,
      "Where --fit writes the calibration (default: cal.json next to the CSV)");
  app->add_option("--field", flags->field,
                  "Local field strength for --fit with optional units, as magcal_fit "
                  "--field (e.g. 48.5uT); default: the data's mean |m|");
  app->add_option("--units", flags->units,
                  "Units of the device's values, for the CSV header (e.g. uT); default "
                  "unknown");
  app->add_flag("-v,--verbose", flags->verbose, "Show every bad line and sequence gap");
  app->add_option("--status", flags->status,
                  "Status on stderr: auto (a live area on a terminal, else a plain line "
                  "every 5 s), tty, plain or none")
      ->check(CLI::IsMember({"auto", "tty", "plain", "none"}))
      ->capture_default_str();
  app->add_option("--summary-json", flags->summary_json,
                  "Also write the final counts as JSON to this file");
  app->add_flag("--reconnect", flags->reconnect,
                "When the device hangs up, wait for the port to come back by its path "
                "(give a /dev/serial/by-id/ link), reopen it and append to the same CSV; "
                "a comment line marks each gap with its time and lost samples");
  app->add_flag("--device-fit", flags->device_fit,
                "Run the device's own calibration (protocol 2: 's' once samples arrive, "
                "'e' at the stop), show its progress, read its calibration back ('g') "
                "and compare it with this program's fit of the same samples");
  app->add_option("--web", flags->web_port,
                  "Serve a live view on http://127.0.0.1:PORT/ (0: any free port), with "
                  "a button that saves the calibration where --fit-output would");
  app->add_option("--web-bind", flags->web_bind,
                  "Address --web listens on: an IP address of this machine (0.0.0.0: "
                  "all); default loopback only")
      ->capture_default_str();
}

std::string folder_of(const std::string& path) {
  const std::size_t slash = path.rfind('/');
  return slash == std::string::npos ? "" : path.substr(0, slash + 1);
}

// Two outputs naming one file, refused before the port is opened: with --force the later
// file would replace the recording (or the calibration).
std::optional<int> check_distinct_outputs(const Flags& flags) {
  const bool calibration = !flags.fit_output.empty();  // --fit or --web
  if (calibration && magcal_apps::same_file(flags.fit_output, flags.output)) {
    return magcal_apps::conflict_error(
        "the fit output " + flags.fit_output + " is the CSV " + flags.output +
        "; give -o another name or --fit-output another file");
  }
  if (!flags.summary_json.empty() &&
      magcal_apps::same_file(flags.summary_json, flags.output)) {
    return magcal_apps::conflict_error("--summary-json " + flags.summary_json +
                                       " is the CSV " + flags.output +
                                       "; give it another file");
  }
  if (!flags.summary_json.empty() && calibration &&
      magcal_apps::same_file(flags.summary_json, flags.fit_output)) {
    return magcal_apps::conflict_error("--summary-json " + flags.summary_json +
                                       " is the fit output " + flags.fit_output +
                                       "; give it another file");
  }
  return std::nullopt;
}

// --web PORT and --web-bind ADDR. The address must be a numeric one: a name would be
// looked up (and could hang without a network), and the Host check compares addresses.
std::optional<int> check_web_flags(const CLI::App& app, const Flags& flags) {
  using magcal_apps::flag_error;
  if (app.count("--web") > 0 && !(flags.web_port >= 0 && flags.web_port <= 65535)) {
    return usage_error(flag_error("--web", "a TCP port from 0 (any free one) to 65535",
                                  std::to_string(flags.web_port)));
  }
  if (app.count("--web-bind") > 0 && app.count("--web") == 0) {
    return usage_error("--web-bind needs --web");
  }
  unsigned char address[16];
  if (inet_pton(AF_INET, flags.web_bind.c_str(), address) != 1 &&
      inet_pton(AF_INET6, flags.web_bind.c_str(), address) != 1) {
    return usage_error(flag_error(
        "--web-bind", "an IP address, e.g. 127.0.0.1, 0.0.0.0 or ::1", flags.web_bind));
  }
  return std::nullopt;
}

// Checks the values CLI11 cannot (ranges, with messages that say what is allowed) and
// fills in the --fit defaults. Returns the exit code of a usage error.
std::optional<int> check_flags(const CLI::App& app, Flags* flags, FitConfig* fit) {
  using magcal_apps::flag_error;
  if (flags->reconnect && flags->device_fit) {
    return usage_error(
        "--reconnect cannot be used with --device-fit: the device's run does not survive "
        "a hang-up (a reset clears it, and samples sent meanwhile are lost to the "
        "comparison)");
  }
  if (app.count("--samples") > 0 && flags->samples < 1) {
    return usage_error(flag_error("--samples", "a whole number of samples >= 1",
                                  std::to_string(flags->samples)));
  }
  if (app.count("--duration") > 0 &&
      !(std::isfinite(flags->duration_s) && flags->duration_s > 0.0)) {
    return usage_error(flag_error("--duration", "a number of seconds > 0",
                                  app["--duration"]->as<std::string>()));
  }
  if (app.count("--until-coverage") > 0 &&
      !(flags->until_coverage >= 1.0 && flags->until_coverage <= 100.0)) {
    return usage_error(flag_error("--until-coverage", "a percentage from 1 to 100",
                                  app["--until-coverage"]->as<std::string>()));
  }
  if (!magcal::logger::is_supported_baud_rate(flags->baud)) {
    std::string rates;
    for (const int rate : magcal::logger::supported_baud_rates()) {
      rates += (rates.empty() ? "" : ", ") + std::to_string(rate);
    }
    return usage_error("baud rate " + std::to_string(flags->baud) +
                       " is not supported; use one of " + rates);
  }
  if (!flags->units.empty() &&
      flags->units.find_first_of(",;\t \"\r\n") != std::string::npos) {
    return usage_error("--units '" + flags->units + "' must be a single word, e.g. uT");
  }
  if (const auto code = check_web_flags(app, *flags)) return code;
  const bool web = flags->web_port >= 0;
  if (!flags->fit_output.empty() && !flags->fit && !web) {
    return usage_error("--fit-output needs --fit or --web");
  }
  if ((flags->fit || web) && flags->fit_output.empty()) {
    flags->fit_output = folder_of(flags->output) + "cal.json";
  }
  if (const auto code = check_distinct_outputs(*flags)) return code;
  if (!flags->field.empty()) {
    double value = 0.0;
    if (!magcal_apps::parse_field(flags->field, &value, &fit->options.field_units)) {
      return usage_error(magcal_apps::field_error(flags->field));
    }
    fit->options.field_strength = value;
  }
  fit->options.raw_units = flags->units;
  std::string error;
  if (!fit->options.Validate(&error)) {
    return usage_error(
        magcal_apps::name_the_flag(error, {{"field_strength", "--field"}}));
  }
  return std::nullopt;
}

// Setup: opens the port, checks the outputs written at the end, creates the CSV.
// Returns the exit code of a failure (printed).
std::optional<int> open_session(const Flags& flags, magcal::logger::SerialPort* port,
                                WebServer* web, magcal::logger::CsvWriter* csv) {
  std::string error;
  const magcal::logger::PortStatus port_status =
      port->open(flags.port, flags.baud, &error);
  if (port_status != magcal::logger::PortStatus::kOk) {
    return fail(port_status == magcal::logger::PortStatus::kUnsupportedBaud ? kExitUsage
                                                                            : kExitInput,
                error);
  }
  // Checked before the CSV is created and the session starts, so that a fit is never
  // computed only to be discarded; the writer still refuses a file that appears during
  // the session.
  for (const std::string& path :
       {flags.fit ? flags.fit_output : "", flags.summary_json}) {
    if (!path.empty() && !magcal_apps::check_new_output(path, flags.force, &error)) {
      return fail(kExitOutput, error);
    }
  }
  if (web != nullptr) {
    if (!web->bind(&error)) return fail(kExitOutput, error);
    if (!flags.fit && !flags.force && magcal_apps::file_exists(flags.fit_output)) {
      magcal_apps::print_message("note: " + flags.fit_output +
                                 " exists: the page's save button will not replace it "
                                 "without --force");
    }
  }
  if (!csv->open(flags.output, flags.force, &error)) return fail(kExitOutput, error);
  csv->set_units(flags.units);
  csv->write_comment(std::string("magcal_log ") + MAGCAL_VERSION_STRING + ": " +
                     flags.port + " at " + std::to_string(flags.baud) +
                     " baud, started " + magcal::utc_now_iso8601());
  return std::nullopt;
}

magcal::logger::MonitorOptions monitor_options(const Flags& flags, const FitConfig& fit) {
  magcal::logger::MonitorOptions options;
  const bool tty = isatty(STDERR_FILENO) != 0;
  if (flags.status == "tty" || (flags.status == "auto" && tty)) {
    options.style = magcal::logger::StatusStyle::kTty;
  } else if (flags.status == "none") {
    options.style = magcal::logger::StatusStyle::kNone;
  } else {
    options.style = magcal::logger::StatusStyle::kPlain;
  }
  options.until_coverage_percent = flags.until_coverage;
  options.fit = fit.options;
  options.fit.on_poor_quality = magcal::OnPoorQuality::kWarn;  // live figures: show
  options.units = flags.units;
  return options;
}

// The page's "save calibration" (--web): fits every sample so far, as --fit does at the
// end, and writes where --fit-output would, under the same --force rule.
WebServer::SaveHandler save_handler(const FitConfig& fit, CalibrationOutput* output,
                                    magcal::logger::Monitor* monitor) {
  using magcal::logger::SaveOutcome;
  return [&fit, output, monitor](const Eigen::Matrix3Xd& raw) -> SaveOutcome {
    if (raw.cols() == 0) return {409, "no samples yet; no calibration written"};
    const magcal::FitSummary summary = magcal::fit(raw, fit.options);
    if (!summary.ok()) {
      return {422, std::string("fit ") + to_string(summary.status) + ": " +
                       summary.message + "; no calibration written"};
    }
    std::string error;
    switch (
        output->write(magcal::to_json(summary.calibration, &summary, nullptr), &error)) {
      case CalibrationOutput::Result::kWritten:
        // (A save that ends as the session stops may miss the terminal; the page has it.)
        monitor->post("web page: wrote " + output->path());
        return {200, "wrote " + output->path() + ": " + summary.message};
      case CalibrationOutput::Result::kExists:
        return {409, error};
      case CalibrationOutput::Result::kFailed:
        break;
    }
    return {500, error};
  };
}

// The loop: reads the port into the CSV until a stop, with the live monitor. Fills
// *session with what the summary needs, the samples in *raw.
std::optional<int> record(const Flags& flags, const FitConfig& fit,
                          magcal::logger::SerialPort* port, WebServer* web,
                          CalibrationOutput* calibration, magcal::logger::CsvWriter* csv,
                          magcal::logger::SessionResult* session, Eigen::Matrix3Xd* raw) {
  // Signals wake the reading loop through a pipe; the monitor thread never sees them.
  magcal_apps::StopSignals signals;
  std::string error;
  if (!signals.install(&error)) return fail(kExitOutput, error);
  magcal::logger::MonitorOptions options = monitor_options(flags, fit);
  options.wake_fd = signals.write_fd();
  if (web != nullptr) {
    options.on_update = [web](const magcal::logger::LiveSnapshot& snapshot) {
      web->publish(snapshot);
    };
  }
  magcal::logger::Monitor monitor(options);
  magcal_apps::StopSignals::without_signals([&] {
    monitor.start();
    if (web != nullptr) web->start(save_handler(fit, calibration, &monitor));
  });
  std::fprintf(stderr, "%s: logging %s at %d baud to %s (Ctrl-C to stop)\n",
               magcal_apps::program_name(), flags.port.c_str(), flags.baud,
               flags.output.c_str());
  if (web != nullptr) {
    magcal_apps::print_message("live view at " + web->url() + " (saves to " +
                               flags.fit_output + ")");
  }

  magcal::logger::LoggerOptions logger_options;
  logger_options.max_samples = flags.samples;
  logger_options.duration_s = flags.duration_s;
  logger_options.verbose = flags.verbose;
  logger_options.device_fit = flags.device_fit;
  if (flags.reconnect) {
    logger_options.reopen = [port, &flags](std::string* error) {
      port->close();
      return port->open(flags.port, flags.baud, error) == magcal::logger::PortStatus::kOk
                 ? port->fd()
                 : -1;
    };
  }
  session->logger =
      magcal::logger::run_logger(port->fd(), signals.read_fd(), signals.received_flag(),
                                 logger_options, csv, &monitor);
  session->signal_number = signals.received();
  monitor.stop();  // its last snapshot reaches the page first
  if (web != nullptr) {
    web->stop(std::string("the session ended: ") +
              magcal::logger::to_string(session->logger.reason));
  }
  port->close();
  *raw = monitor.samples();
  return std::nullopt;
}

// The summary: closes the CSV, reports, fits, writes cal.json and the summary JSON.
// Returns the exit code.
int finish(const Flags& flags, const FitConfig& fit, CalibrationOutput* calibration,
           magcal::logger::CsvWriter* csv, const Eigen::Matrix3Xd& raw,
           magcal::logger::SessionResult* session) {
  int exit_code = kExitOk;
  std::string error;
  if (!csv->close(&error)) exit_code = fail(kExitOutput, error);
  if (flags.fit && raw.cols() > 0) session->fit = magcal::fit(raw, fit.options);
  const bool fitted = session->fit.has_value() && session->fit->ok();
  session->coverage = magcal::logger::Monitor::coverage_of(
      raw, fitted ? &session->fit->calibration : nullptr, magcal::CoverageOptions());
  magcal::logger::print_summary(*session);

  const StopReason reason = session->logger.reason;
  if (exit_code == kExitOk &&
      (reason == StopReason::kHangUp || reason == StopReason::kReadError)) {
    exit_code = kExitHangUp;
  }
  if (reason == StopReason::kWriteError) exit_code = kExitOutput;
  if (exit_code == kExitOk && session->logger.counts.samples == 0) {
    exit_code = fail(kExitInput, "no sample received; check the port and baud rate");
  }
  if (session->fit.has_value()) {
    const magcal::FitSummary& summary = *session->fit;
    std::fprintf(stderr, "%s\n", summary.BriefReport().c_str());
    // A refused fit outranks a hang-up (4): the CSV is safe either way, but a script
    // that asked for --fit must learn that there is no calibration.
    const bool may_override = exit_code == kExitOk || exit_code == kExitHangUp;
    if (!summary.ok()) {
      magcal_apps::print_message(std::string("fit ") + to_string(summary.status) + ": " +
                                 summary.message + "; no calibration written");
      if (may_override) exit_code = kExitFitRefused;
    } else if (calibration->write(magcal::to_json(summary.calibration, &summary, nullptr),
                                  &error) == CalibrationOutput::Result::kWritten) {
      magcal_apps::print_message("wrote " + flags.fit_output);
    } else {
      magcal_apps::print_message(error);
      if (may_override) exit_code = kExitOutput;
    }
  }
  if (flags.device_fit) {
    // Compared with a fit as the device makes it: the symmetric model, no field.
    session->device = magcal::logger::compare_with_host(
        session->logger.device, raw, session->logger.device_tail, magcal::FitOptions());
    const bool accepted = magcal::logger::print_device_fit(*session);
    if (!accepted && (exit_code == kExitOk || exit_code == kExitHangUp)) {
      exit_code = kExitFitRefused;  // no calibration from the device, as with --fit
    }
  }
  if (!flags.summary_json.empty()) {
    const std::string json = magcal::logger::summary_json(*session, exit_code).dump(2);
    if (!magcal_apps::write_outputs({{"--summary-json", flags.summary_json, json + "\n"}},
                                    flags.force, &error)) {
      magcal_apps::print_message(error);
      if (exit_code == kExitOk) exit_code = kExitOutput;
    }
  }
  return exit_code;
}

}  // namespace

int main(int argc, char** argv) {
  magcal_apps::set_program_name("magcal_log");
  // Ceres' glog warnings from a struggling solve are noise here: every failure is a
  // FitStatus and a sentence (solver_logging.h).
  magcal::quiet_solver_logging();
  CLI::App app{
      "magcal_log: log a magnetometer from a serial port to a CSV that magcal_fit "
      "reads.\n"
      "Lines: 'x,y,z', '$MAG,<seq>,x,y,z*HH' (checksummed), '# message' (see "
      "docs/protocol.md).\nExit codes (docs/exit_codes.md), the first that applies: 3 "
      "usage, 1 port error, 5 output error, 2 fit refused, 4 device hung up, 1 no "
      "samples, 0 stopped as asked."};
  app.set_version_flag("--version", std::string("magcal_log ") + MAGCAL_VERSION_STRING);
  Flags flags;
  add_flags(&app, &flags);
  if (const auto code = magcal_apps::parse_command_line(&app, argc, argv)) return *code;
  FitConfig fit;
  if (const auto code = check_flags(app, &flags, &fit)) return *code;

  magcal::logger::SerialPort port;
  std::unique_ptr<WebServer> web;
  if (flags.web_port >= 0) {
    magcal::logger::WebOptions web_options;
    web_options.bind_address = flags.web_bind;
    web_options.port = flags.web_port;
    web_options.save_path = flags.fit_output;
    web_options.coverage_cells = magcal::CoverageOptions().cells;  // the monitor's
    web = std::make_unique<WebServer>(web_options);
  }
  magcal::logger::CsvWriter csv;
  if (const auto code = open_session(flags, &port, web.get(), &csv)) return *code;
  magcal::logger::SessionResult session;
  session.output = flags.output;
  CalibrationOutput calibration(flags.fit_output, flags.force);
  Eigen::Matrix3Xd raw;
  if (const auto code =
          record(flags, fit, &port, web.get(), &calibration, &csv, &session, &raw)) {
    return *code;
  }
  return finish(flags, fit, &calibration, &csv, raw, &session);
}
