// magcal_fit: fit a hard/soft-iron calibration to a magnetometer log.
//
//   magcal_fit data.csv                      short report on stdout
//   magcal_fit data.csv -o cal.json          also write the calibration (never overwrites
//                                            an existing file without --force)
//   magcal_fit - --format json < data.csv    JSON on stdout, log on stdin
//   magcal_fit data.csv --format c-header    a C header of floats for firmware
//   magcal_fit --apply cal.json data.csv     calibrated samples as CSV on stdout
//   magcal_fit data.csv --plot fit.svg       the SVG report (never overwrites without
//                                            --force)
//
// Exit codes (the apps' one table, docs/exit_codes.md):
//   0 fitted (or --apply done); 1 the input (or the --apply calibration) is missing,
//   unreadable or malformed; 2 the data cannot support a calibration (stderr says why);
//   3 bad usage; 5 an output exists without --force or cannot be made or written (then
//   none is written).
#include <CLI/CLI.hpp>
#include <cstdio>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "cli.h"
#include "exports.h"
#include "field_arg.h"
#include "magcal/fit.h"
#include "magcal/read.h"
#include "magcal/solver_logging.h"
#include "magcal/version.h"
#include "output.h"
#include "output_file.h"
#include "same_file.h"

namespace {

using magcal_apps::display_name;
using magcal_apps::fail;
using magcal_apps::kExitFitRefused;
using magcal_apps::kExitInput;
using magcal_apps::kExitOk;
using magcal_apps::kExitOutput;
using magcal_apps::usage_error;

struct Flags {
  std::string input;
  std::string output;
  bool force = false;
  std::string format = "text";
  std::string columns;
  std::string accel_columns;
  std::string gyro_columns;
  std::string accel;  // --accel FILE: an accelerometer log merged by time
  bool strict = false;
  std::string field;
  std::string model = "symmetric";
  std::string loss = "huber";
  double max_heading_error_deg = magcal::FitOptions().max_heading_error_deg;
  double min_coverage_percent = 100.0 * magcal::FitOptions().min_coverage;
  double max_refit_ratio = magcal::FitOptions().stability.max_refit_ratio;
  std::string weighting = magcal::to_string(magcal::FitOptions().weighting);
  std::optional<double> inclination_deg;
  std::string attitudes = magcal::to_string(magcal::FitOptions().attitudes);
  bool no_accel = false;  // --no-accel: the log's accelerometer is not used
  bool no_gyro = false;   // --no-gyro: no gyroscope-aided fit
  double gyro_pair_seconds = magcal::FitOptions().gyroscope.pair_seconds;
  double max_gyro_shift = magcal::FitOptions().gyroscope.max_shift_ratio;
  double max_gyro_delay_ms = 1e3 * magcal::FitOptions().gyroscope.max_delay_s;
  std::int64_t max_samples = 0;
  bool verbose = false;
  std::string apply;  // --apply CAL.json: calibrate the input instead of fitting
  std::string plot;   // --plot FILE.svg: the SVG report
  // The flags given that only a fit uses, as typed ("--plot"), for --apply's refusal.
  std::vector<std::string> fit_flags_given;
  bool model_given = false;  // --model was given (the report says "default" if not)
};

// The flags that only a fit uses: --apply refuses them rather than ignore them.
constexpr const char* kFitOnlyFlags[] = {"--plot",
                                         "--format",
                                         "--model",
                                         "--loss",
                                         "--field",
                                         "--max-heading-error",
                                         "--min-coverage",
                                         "--weighting",
                                         "--inclination",
                                         "--no-accel",
                                         "--force",
                                         "--max-refit-ratio",
                                         "--attitudes",
                                         "--no-gyro",
                                         "--gyro-pair-seconds",
                                         "--max-gyro-shift",
                                         "--max-gyro-delay-ms"};

struct Config {
  magcal::ReadOptions read;
  magcal::FitOptions fit;
  const magcal_fit::OutputFormat* format = nullptr;
};

// The option fields behind magcal_fit's flags, for magcal_apps::name_the_flag().
std::string name_the_flag(const std::string& why) {
  return magcal_apps::name_the_flag(why,
                                    {{"max_heading_error_deg", "--max-heading-error"},
                                     {"min_coverage", "--min-coverage"},
                                     {"stability.max_refit_ratio", "--max-refit-ratio"},
                                     {"gyroscope.pair_seconds", "--gyro-pair-seconds"},
                                     {"gyroscope.max_shift_ratio", "--max-gyro-shift"},
                                     {"gyroscope.max_delay_s", "--max-gyro-delay-ms"},
                                     {"inclination_deg", "--inclination"},
                                     {"field_strength", "--field"},
                                     {"max_samples", "--max-samples"},
                                     {"columns", "--columns"},
                                     {"accel_columns", "--accel-columns"},
                                     {"gyro_columns", "--gyro-columns"},
                                     {"accel_file", "--accel"},
                                     {"model", "--model"},
                                     {"loss", "--loss"}});
}

// "a,b,c" as {"a", "b", "c"}; "" as {}.
std::vector<std::string> split_list(const std::string& text) {
  std::vector<std::string> items;
  if (text.empty()) return items;
  std::string rest = text;
  for (std::size_t at; (at = rest.find(',')) != std::string::npos;
       rest.erase(0, at + 1)) {
    items.push_back(rest.substr(0, at));
  }
  items.push_back(rest);
  return items;
}

// Turns flags into options; on bad usage returns false with the reason.
bool make_config(const Flags& flags, Config* config, std::string* error) {
  config->format = magcal_fit::find_output_format(flags.format);
  if (config->format == nullptr) {
    *error = "--format: unknown format '" + flags.format + "'";
    return false;
  }
  config->read.columns = split_list(flags.columns);
  config->read.accel_columns = split_list(flags.accel_columns);
  config->read.gyro_columns = split_list(flags.gyro_columns);
  config->read.accel_file = flags.accel;
  config->read.strict = flags.strict;
  config->read.max_samples = flags.max_samples;
  std::string why;
  if (!config->read.Validate(&why)) {
    *error = name_the_flag(why);
    return false;
  }
  if (!magcal::parse_model(flags.model, &config->fit.model)) {
    *error = "--model: unknown model '" + flags.model +
             "' (sphere, diagonal, symmetric or auto)";
    return false;
  }
  if (!magcal::parse_loss(flags.loss, &config->fit.loss)) {
    *error = "--loss: unknown loss '" + flags.loss + "' (none, huber or cauchy)";
    return false;
  }
  if (!flags.field.empty()) {
    double value = 0.0;
    if (!magcal_apps::parse_field(flags.field, &value, &config->fit.field_units)) {
      *error = magcal_apps::field_error(flags.field);
      return false;
    }
    config->fit.field_strength = value;
  }
  config->fit.max_heading_error_deg = flags.max_heading_error_deg;
  if (!(flags.min_coverage_percent >= 0.0 && flags.min_coverage_percent <= 100.0)) {
    *error = "--min-coverage must be a percentage from 0 to 100";
    return false;
  }
  config->fit.min_coverage = flags.min_coverage_percent / 100.0;
  config->fit.stability.max_refit_ratio = flags.max_refit_ratio;
  if (!magcal::parse_weighting(flags.weighting, &config->fit.weighting)) {
    *error =
        "--weighting: unknown weighting '" + flags.weighting + "' (balanced or time)";
    return false;
  }
  config->fit.inclination_deg = flags.inclination_deg;
  if (!magcal::parse_attitudes(flags.attitudes, &config->fit.attitudes)) {
    *error = "--attitudes: unknown value '" + flags.attitudes + "' (auto, level or any)";
    return false;
  }
  config->fit.accelerometer.use = !flags.no_accel;
  config->fit.gyroscope.use = !flags.no_gyro;
  config->fit.gyroscope.pair_seconds = flags.gyro_pair_seconds;
  config->fit.gyroscope.max_shift_ratio = flags.max_gyro_shift;
  config->fit.gyroscope.max_delay_s = 1e-3 * flags.max_gyro_delay_ms;
  config->fit.verbose = flags.verbose;
  if (!config->fit.Validate(&why)) {
    *error = name_the_flag(why);
    return false;
  }
  return true;
}

// Refuses two of -o, --plot and the input naming one file: with --force one would
// silently replace the other (the JSON by the SVG, or the recording by the calibration).
bool distinct_paths(const Flags& flags, std::string* error) {
  std::vector<std::pair<std::string, std::string>> named;  // flag, path
  if (flags.input != "-") named.push_back({"the input", flags.input});
  if (!flags.output.empty()) named.push_back({"-o", flags.output});
  if (!flags.plot.empty()) named.push_back({"--plot", flags.plot});
  for (std::size_t i = 0; i < named.size(); ++i) {
    for (std::size_t j = i + 1; j < named.size(); ++j) {
      if (magcal_apps::same_file(named[i].second, named[j].second)) {
        *error = named[j].first + " " + named[j].second + " and " + named[i].first + " " +
                 named[i].second + " are the same file; choose another " +
                 named[j].first + " path";
        return false;
      }
    }
  }
  return true;
}

// Reads the input into *samples; on failure returns the exit code (the message printed).
std::optional<int> read_input(const std::string& input,
                              const magcal::ReadOptions& options,
                              magcal::Samples* samples, magcal::ReadReport* report) {
  const std::string name = display_name(input);
  *report = magcal::read_samples(input, options, samples);
  if (report->status == magcal::ReadReport::Status::kInvalidOptions) {
    return usage_error(report->message);
  }
  if (report->status == magcal::ReadReport::Status::kIoError) {
    return fail(kExitInput, report->message);  // the message names the file
  }
  if (!report->ok()) {
    // A refusal about the columns names them itself; any other says which were read.
    const std::string columns = report->DescribeColumns();
    if (report->status != magcal::ReadReport::Status::kBadColumns && !columns.empty()) {
      magcal_apps::print_message(name + ": " + report->message);
      return fail(kExitInput, name + ": columns: " + columns);
    }
    return fail(kExitInput, name + ": " + report->message);
  }
  if (!report->message.empty()) {
    magcal_apps::print_message(name + ": warning: " + report->message);
  }
  return std::nullopt;
}

// Prints why the fit was refused and writes --plot's figure of it; returns the exit code.
// A refusal about one sample names its line, as the reader's messages do.
int refused(const Flags& flags, const magcal::Samples& samples,
            const magcal::ReadReport& read, const magcal::FitSummary& summary) {
  if (summary.status == magcal::FitStatus::kInvalidOptions) {
    return usage_error(summary.message);
  }
  std::string where = display_name(flags.input);
  const std::int64_t sample = summary.offending_sample;
  if (sample >= 0 && static_cast<std::size_t>(sample) < samples.line_numbers.size()) {
    where += ": line " +
             std::to_string(samples.line_numbers[static_cast<std::size_t>(sample)]) +
             " (sample " + std::to_string(sample) + ")";
  }
  magcal_apps::print_message(where + ": cannot calibrate (" +
                             magcal::to_string(summary.status) + "): " + summary.message);
  // Which columns were fitted (and which others look like a sensor), on a line of its
  // own: the first line stays the one sentence to act on.
  const std::string columns = read.DescribeColumns();
  if (!columns.empty()) {
    magcal_apps::print_message(display_name(flags.input) + ": columns: " + columns);
  }
  if (flags.verbose) std::fprintf(stderr, "%s", summary.BriefReport().c_str());
  if (!flags.plot.empty()) {
    // The figure helps most here: which directions are missing. The exit code stays the
    // refusal's whatever happens to it.
    std::string svg, error;
    const magcal_fit::FitResult result{flags.input, &samples, &read, &summary, false};
    if (!magcal_fit::make_plot(result, &svg, &error)) {
      magcal_apps::print_message("--plot: no figure: " + error);
    } else if (!magcal_apps::write_outputs({{"--plot", flags.plot, std::move(svg)}},
                                           flags.force, &error)) {
      magcal_apps::print_message(error);
    } else {
      magcal_apps::print_message("wrote the refusal's figure to " + flags.plot);
    }
  }
  return kExitFitRefused;
}

// --apply fits nothing: the flags that only a fit uses are refused, not ignored.
std::optional<int> refuse_fit_flags(const Flags& flags) {
  if (flags.fit_flags_given.empty()) return std::nullopt;
  std::string given;
  for (const std::string& flag : flags.fit_flags_given) {
    given += (given.empty() ? "" : ", ") + flag;
  }
  return usage_error(
      "--apply only calibrates the input (CSV on stdout) and fits "
      "nothing: drop " +
      given);
}

// Makes every output in memory, then writes the files (all or none), then stdout.
int write_results(const Flags& flags, const Config& config,
                  const magcal_fit::FitResult& result) {
  std::string text;
  std::string error;
  if (!config.format->write(result, &text, &error)) {
    return fail(kExitOutput, display_name(flags.input) + ": " + error);
  }
  std::vector<magcal_apps::OutputText> files;
  if (!flags.output.empty()) {
    files.push_back({"-o", flags.output, magcal_fit::write_json(result)});
  }
  if (!flags.plot.empty()) {
    std::string svg;
    if (!magcal_fit::make_plot(result, &svg, &error)) {
      return fail(kExitOutput, "--plot: " + error);
    }
    files.push_back({"--plot", flags.plot, std::move(svg)});
  }
  if (!magcal_apps::write_outputs(files, flags.force, &error)) {
    return fail(kExitOutput, error);
  }
  std::fwrite(text.data(), 1, text.size(), stdout);
  return std::fflush(stdout) == 0 ? kExitOk : kExitOutput;
}

int run(const Flags& flags) {
  Config config;
  std::string error;
  if (!make_config(flags, &config, &error)) return usage_error(error);
  if (!flags.apply.empty()) {
    if (const auto code = refuse_fit_flags(flags)) return *code;
    if (!flags.output.empty())
      return usage_error("--apply writes CSV on stdout: drop -o");
    if (!flags.accel.empty() || !flags.accel_columns.empty() ||
        !flags.gyro_columns.empty()) {
      return usage_error(
          "--apply calibrates the magnetometer only: drop --accel, --accel-columns and "
          "--gyro-columns");
    }
    return magcal_fit::run_apply(flags.apply, flags.input, config.read);
  }
  if (!distinct_paths(flags, &error)) return magcal_apps::conflict_error(error);
  // Checked before the input is read: a fit is never computed only to be thrown away.
  for (const std::string& path : {flags.output, flags.plot}) {
    if (!path.empty() && !magcal_apps::check_new_output(path, flags.force, &error)) {
      return fail(kExitOutput, error);
    }
  }
  magcal::Samples samples;
  magcal::ReadReport read;
  if (const auto code = read_input(flags.input, config.read, &samples, &read)) {
    return *code;
  }
  config.fit.raw_units = samples.units;  // known once the input is read
  const magcal::FitSummary summary = magcal::fit(samples, config.fit);
  if (!summary.ok()) return refused(flags, samples, read, summary);
  return write_results(
      flags, config,
      {flags.input, &samples, &read, &summary, flags.verbose, flags.model_given});
}

}  // namespace

int main(int argc, char** argv) {
  magcal_apps::set_program_name("magcal_fit");
  // Ceres' glog warnings from a struggling solve are noise here: every failure is a
  // FitStatus and a sentence (solver_logging.h).
  magcal::quiet_solver_logging();
  Flags flags;
  CLI::App app{
      "Fits a hard/soft-iron calibration h = W (m - b) to a 3-axis magnetometer log.\n"
      "Exit codes (docs/exit_codes.md): 0 fitted; 1 unreadable or malformed input; 2 "
      "the\n"
      "data cannot support a calibration (stderr says why); 3 bad usage; 5 an output\n"
      "exists without --force or cannot be written.",
      "magcal_fit"};
  app.set_version_flag("--version", std::string("magcal_fit ") + magcal::version());
  app.add_option("input", flags.input, "Log file (CSV, TSV, whitespace), or - for stdin")
      ->required();
  app.add_option(
      "-o,--output", flags.output,
      "Write the calibration JSON here (refuses to overwrite without --force)");
  app.add_flag("--force", flags.force, "Overwrite the -o (and --plot) file if it exists");
  std::string formats;
  for (const auto& f : magcal_fit::output_formats()) {
    formats += std::string(formats.empty() ? "" : "; ") + f.name + ": " + f.help;
  }
  app.add_option("--format", flags.format, "Output on stdout: " + formats);
  app.add_option("--columns", flags.columns,
                 "Magnetometer columns: three header names (mx,my,mz) or 1-based "
                 "indices (7,8,9); default: detect");
  app.add_option("--accel-columns", flags.accel_columns,
                 "Accelerometer columns, as --columns; default: detect by name (acc_x, "
                 "ax, accel_x_g...)");
  app.add_option("--gyro-columns", flags.gyro_columns,
                 "Gyroscope columns, as --columns; default: detect by name (gyr_x, gx, "
                 "gyro_x_dps...)");
  app.add_option(
      "--accel", flags.accel,
      "An accelerometer (and gyroscope) log with its own time column, merged "
      "onto the input's times by interpolation; the input needs a time column");
  app.add_flag("--strict", flags.strict, "Any malformed line is an error (exit 1)");
  app.add_option("--field", flags.field,
                 "Local field strength with optional units, e.g. 48.5uT; default: "
                 "keep input units (det W = 1)");
  app.add_option("--model", flags.model, "sphere, diagonal, symmetric (default) or auto");
  app.add_option("--loss", flags.loss, "none, huber (default) or cauchy");
  app.add_option("--max-heading-error", flags.max_heading_error_deg,
                 "Refuse (exit 2) when the predicted RMS heading error over the "
                 "attitudes of use exceeds this, degrees (default 2)");
  app.add_option("--min-coverage", flags.min_coverage_percent,
                 "Also refuse when fewer than this percentage of the sphere's direction "
                 "cells hold samples (default 0: the heading error decides)");
  app.add_option("--max-refit-ratio", flags.max_refit_ratio,
                 "Refuse (exit 2) as unstable when refits on halves of the data differ "
                 "by more than this many predicted standard deviations per parameter "
                 "(default 3; 0: no check)");
  app.add_option("--weighting", flags.weighting,
                 "balanced (default: each region of field directions counts about "
                 "equally) or time (every sample equally)");
  app.add_option("--inclination", flags.inclination_deg,
                 "The field's inclination (dip) here, degrees (World Magnetic Model); "
                 "default: from the accelerometer, else 60");
  app.add_option("--attitudes", flags.attitudes,
                 "The attitudes of use the verdict is over: auto (default: the "
                 "accelerometer's verticals, else a sweep's axis, else every attitude), "
                 "level (used turning about the axis the log turned about: a vehicle) or "
                 "any");
  app.add_flag("--no-accel", flags.no_accel,
               "Do not use the log's accelerometer (its gyroscope still serves the "
               "gyroscope-aided fit: --no-gyro)");
  app.add_flag("--no-gyro", flags.no_gyro,
               "Do not use the log's gyroscope for the gyroscope-aided fit");
  app.add_option("--gyro-pair-seconds", flags.gyro_pair_seconds,
                 "Seconds between the two samples of a pair of the gyroscope-aided fit "
                 "(default 1)");
  app.add_option("--max-gyro-shift", flags.max_gyro_shift,
                 "Keep the gyroscope-aided calibration only when it turns the field "
                 "directions by at most this many of the magnitude-only fit's predicted "
                 "direction errors (default 3)");
  app.add_option("--max-gyro-delay-ms", flags.max_gyro_delay_ms,
                 "Largest timing offset between the magnetometer and the gyroscope "
                 "believed, ms; beyond it the gyroscope-aided fit is not used (default "
                 "100)");
  app.add_option("--max-samples", flags.max_samples,
                 "Keep at most N samples, chosen to preserve coverage (0: all)");
  app.add_flag("-v,--verbose", flags.verbose, "Print the full fit and read reports");
  app.add_option("--apply", flags.apply,
                 "Do not fit: apply this calibration JSON to the input and write the "
                 "calibrated samples as CSV on stdout, streaming");
  app.add_option("--plot", flags.plot,
                 "Write the SVG report here: raw samples and fitted ellipse, calibrated "
                 "samples, coverage map (refuses to overwrite without --force)");
  if (const auto code = magcal_apps::parse_command_line(&app, argc, argv)) return *code;
  for (const char* flag : kFitOnlyFlags) {
    if (app.count(flag) > 0) flags.fit_flags_given.push_back(flag);
  }
  flags.model_given = app.count("--model") > 0;
  return run(flags);
}
