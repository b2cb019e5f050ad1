// magcal_fit: fit a hard/soft-iron calibration to a magnetometer log.
//
//   magcal_fit data.csv                      short report on stdout
//   magcal_fit data.csv -o cal.json          also write the calibration (never overwrites
//                                            an existing file without --force)
//   magcal_fit - --format json < data.csv    JSON on stdout, log on stdin
//   magcal_fit data.csv --format c-header    a C header of floats for firmware
//   magcal_fit --apply cal.json data.csv     calibrated samples as CSV on stdout
//   magcal_fit data.csv --plot fit.svg       the SVG report (never overwrites without
//   --force)
//
// Exit codes (README "magcal_fit"):
//   0 fitted; 1 unreadable or malformed input; 2 the data cannot support a calibration
//   (stderr says why); 3 bad usage.
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cerrno>
#include <charconv>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "exports.h"
#include "field_arg.h"
#include "magcal/fit.h"
#include "magcal/read.h"
#include "magcal/version.h"
#include "output.h"
#include "same_file.h"

namespace {

constexpr int kExitFitted = 0;
constexpr int kExitBadInput = 1;
constexpr int kExitCannotCalibrate = 2;
constexpr int kExitUsage = 3;

struct Flags {
  std::string input;
  std::string output;
  bool force = false;
  std::string format = "text";
  std::string columns;
  bool strict = false;
  std::string field;
  std::string model = "symmetric";
  std::string loss = "huber";
  double max_heading_error_deg = magcal::FitOptions().max_heading_error_deg;
  std::int64_t max_samples = 0;
  bool verbose = false;
  std::string apply;  // --apply CAL.json: calibrate the input instead of fitting
  std::string plot;   // --plot FILE.svg: the SVG report
};

struct Config {
  magcal::ReadOptions read;
  magcal::FitOptions fit;
  const magcal_fit::OutputFormat* format = nullptr;
  std::string field_units;
};

int usage_error(const std::string& message) {
  std::fprintf(stderr, "magcal_fit: %s\nRun with --help for more information.\n",
               message.c_str());
  return kExitUsage;
}

std::string display_name(const std::string& input) {
  return input == "-" ? "<stdin>" : input;
}

// An options struct's Validate() message starts with the field's name
// ("max_heading_error_deg must be ..."): the user typed a flag, so name that instead.
std::string name_the_flag(const std::string& why) {
  static const std::pair<const char*, const char*> kFlags[] = {
      {"max_heading_error_deg", "--max-heading-error"},
      {"field_strength", "--field"},
      {"max_samples", "--max-samples"},
      {"columns", "--columns"},
      {"model", "--model"},
      {"loss", "--loss"},
  };
  for (const auto& [field, flag] : kFlags) {
    const std::string name = field;
    if (why.compare(0, name.size(), name) == 0) return flag + why.substr(name.size());
  }
  return why;
}

// Turns flags into options; on bad usage returns false with the reason.
bool make_config(const Flags& flags, Config* config, std::string* error) {
  config->format = magcal_fit::find_output_format(flags.format);
  if (config->format == nullptr) {
    *error = "--format: unknown format '" + flags.format + "'";
    return false;
  }
  if (!flags.columns.empty()) {
    std::string rest = flags.columns;
    for (std::size_t at; (at = rest.find(',')) != std::string::npos;
         rest.erase(0, at + 1)) {
      config->read.columns.push_back(rest.substr(0, at));
    }
    config->read.columns.push_back(rest);
  }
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
    if (!magcal_apps::parse_field(flags.field, &value, &config->field_units)) {
      *error = magcal_apps::field_error(flags.field);
      return false;
    }
    config->fit.field_strength = value;
  }
  config->fit.max_heading_error_deg = flags.max_heading_error_deg;
  config->fit.verbose = flags.verbose;
  if (!config->fit.Validate(&why)) {
    *error = name_the_flag(why);
    return false;
  }
  return true;
}

// One file to write: its path, its text, and the open stream while staged.
struct PendingFile {
  std::string flag;  // "-o" or "--plot", for messages
  std::string path;
  std::string text;
  std::string staged;  // the file written: path itself, or a temporary with force
  bool created = false;
};

// Writes every file or none: each is created and written first (exclusively, never over
// an existing file, unless force, in which case as a temporary beside it); only when all
// are written are the temporaries renamed over their targets. On a failure everything
// created is removed, so a missing --plot directory leaves no -o file behind.
bool write_files(std::vector<PendingFile>* files, bool force, std::string* error) {
  auto undo = [files] {
    for (PendingFile& f : *files) {
      if (f.created) std::remove(f.staged.c_str());
      f.created = false;
    }
  };
  for (PendingFile& f : *files) {
    f.staged = force ? f.path + ".tmp." + std::to_string(::getpid()) : f.path;
    std::FILE* file = std::fopen(f.staged.c_str(), "wx");
    if (file == nullptr) {
      *error = f.flag + ": cannot create '" + f.staged + "': " + std::strerror(errno);
      undo();
      return false;
    }
    f.created = true;
    const bool written =
        std::fwrite(f.text.data(), 1, f.text.size(), file) == f.text.size();
    const bool closed = std::fclose(file) == 0;
    if (!written || !closed) {
      *error = f.flag + ": cannot write '" + f.staged + "': " + std::strerror(errno);
      undo();
      return false;
    }
  }
  if (!force) return true;
  for (PendingFile& f : *files) {
    if (std::rename(f.staged.c_str(), f.path.c_str()) != 0) {
      *error = f.flag + ": cannot replace '" + f.path + "': " + std::strerror(errno);
      undo();  // the temporaries not yet renamed
      return false;
    }
    f.created = false;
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

int run(const Flags& flags) {
  Config config;
  std::string error;
  if (!make_config(flags, &config, &error)) return usage_error(error);
  if (!flags.apply.empty()) {
    if (!flags.output.empty())
      return usage_error("--apply writes CSV on stdout: drop -o");
    return magcal_fit::run_apply(flags.apply, flags.input, config.read);
  }
  if (!distinct_paths(flags, &error)) return usage_error(error);
  if (!flags.output.empty() && !flags.force) {
    std::error_code ec;
    if (std::filesystem::exists(flags.output, ec)) {
      return usage_error(flags.output + " exists; use --force to overwrite it");
    }
  }
  if (!flags.plot.empty() && !flags.force) {
    std::error_code ec;
    if (std::filesystem::exists(flags.plot, ec)) {
      return usage_error(flags.plot + " exists; use --force to overwrite it");
    }
  }

  const std::string name = display_name(flags.input);
  magcal::Samples samples;
  const magcal::ReadReport read =
      magcal::read_samples(flags.input, config.read, &samples);
  if (read.status == magcal::ReadReport::Status::kInvalidOptions) {
    return usage_error(read.message);
  }
  if (read.status == magcal::ReadReport::Status::kIoError) {
    std::fprintf(stderr, "magcal_fit: %s\n", read.message.c_str());  // names the file
    return kExitBadInput;
  }
  if (!read.ok()) {
    std::fprintf(stderr, "magcal_fit: %s: %s\n", name.c_str(), read.message.c_str());
    return kExitBadInput;
  }
  if (!read.message.empty()) {
    std::fprintf(stderr, "magcal_fit: %s: warning: %s\n", name.c_str(),
                 read.message.c_str());
  }

  magcal::FitSummary summary = magcal::fit(samples.raw, config.fit);
  if (summary.status == magcal::FitStatus::kInvalidOptions) {
    return usage_error(summary.message);
  }
  if (!summary.ok()) {
    // A refusal about one sample names its line, as the reader's messages do.
    std::string where = name;
    const std::int64_t sample = summary.offending_sample;
    if (sample >= 0 && static_cast<std::size_t>(sample) < samples.line_numbers.size()) {
      where += ": line " +
               std::to_string(samples.line_numbers[static_cast<std::size_t>(sample)]) +
               " (sample " + std::to_string(sample) + ")";
    }
    std::fprintf(stderr, "magcal_fit: %s: cannot calibrate (%s): %s\n", where.c_str(),
                 magcal::to_string(summary.status), summary.message.c_str());
    if (flags.verbose) std::fprintf(stderr, "%s", summary.BriefReport().c_str());
    return kExitCannotCalibrate;
  }
  summary.calibration.raw_units = samples.units;
  summary.calibration.field_units =
      config.fit.field_strength ? config.field_units : samples.units;

  const magcal_fit::FitResult result{flags.input, &samples, &read, &summary,
                                     flags.verbose};
  // Every output is made in memory first, so that a failure writes nothing.
  std::string text;
  if (!config.format->write(result, &text, &error)) {
    std::fprintf(stderr, "magcal_fit: %s: %s\n", name.c_str(), error.c_str());
    return kExitBadInput;
  }
  std::vector<PendingFile> files;
  if (!flags.output.empty()) {
    files.push_back({"-o", flags.output, magcal_fit::write_json(result)});
  }
  if (!flags.plot.empty()) {
    std::string svg;
    if (!magcal_fit::make_plot(result, &svg, &error)) {
      std::fprintf(stderr, "magcal_fit: --plot: %s\n", error.c_str());
      return kExitBadInput;
    }
    files.push_back({"--plot", flags.plot, std::move(svg)});
  }
  if (!write_files(&files, flags.force, &error)) {
    std::fprintf(stderr, "magcal_fit: %s\n", error.c_str());
    return kExitBadInput;
  }
  std::fwrite(text.data(), 1, text.size(), stdout);
  return std::fflush(stdout) == 0 ? kExitFitted : kExitBadInput;
}

}  // namespace

int main(int argc, char** argv) {
  Flags flags;
  CLI::App app{
      "Fits a hard/soft-iron calibration h = W (m - b) to a 3-axis magnetometer log.\n"
      "Exit codes: 0 fitted; 1 unreadable or malformed input; 2 the data cannot support\n"
      "a calibration (stderr says why); 3 bad usage.",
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
  app.add_flag("--strict", flags.strict, "Any malformed line is an error (exit 1)");
  app.add_option("--field", flags.field,
                 "Local field strength with optional units, e.g. 48.5uT; default: "
                 "keep input units (det W = 1)");
  app.add_option("--model", flags.model, "sphere, diagonal, symmetric (default) or auto");
  app.add_option("--loss", flags.loss, "none, huber (default) or cauchy");
  app.add_option("--max-heading-error", flags.max_heading_error_deg,
                 "Refuse (exit 2) when the predicted RMS heading error exceeds this, "
                 "degrees (default 1)");
  app.add_option("--max-samples", flags.max_samples,
                 "Keep at most N samples, chosen to preserve coverage (0: all)");
  app.add_flag("-v,--verbose", flags.verbose, "Print the full fit and read reports");
  app.add_option("--apply", flags.apply,
                 "Do not fit: apply this calibration JSON to the input and write the "
                 "calibrated samples as CSV on stdout, streaming");
  app.add_option("--plot", flags.plot,
                 "Write the SVG report here: raw samples and fitted ellipse, calibrated "
                 "samples, coverage map (refuses to overwrite without --force)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help, --version
    return usage_error(e.what());
  }
  return run(flags);
}
