// magcal_fit's output formats. Each format is one function from the run's results to
// text; adding one (e.g. a C header) is a new function and one row in output_formats().
#ifndef MAGCAL_APPS_MAGCAL_FIT_OUTPUT_H_
#define MAGCAL_APPS_MAGCAL_FIT_OUTPUT_H_

#include <cstddef>
#include <string>
#include <vector>

#include "magcal/fit.h"
#include "magcal/read.h"

namespace magcal_fit {

// Everything a format may print. summary.calibration holds the units (raw_units,
// field_units) that main.cc passed to the fit in FitOptions.
struct FitResult {
  std::string input;  // the input path as given ("-" for stdin)
  const magcal::Samples* samples = nullptr;
  const magcal::ReadReport* read_report = nullptr;
  const magcal::FitSummary* summary = nullptr;
  bool verbose = false;
  // --model was given: the library's model_reason "requested" is then what the report
  // says; without it the model is the default one and the report says so.
  bool model_given = false;
};

struct OutputFormat {
  const char* name;  // the --format value
  const char* help;  // one line for --help
  // The text for stdout; false, with the reason in *error, when there is none (a C
  // header of values beyond float).
  bool (*write)(const FitResult& result, std::string* text, std::string* error);
};

// The short human report: samples, offset, soft-iron matrix, field, RMS before/after;
// with verbose also the full reports and the input lines of outliers and saturated
// readings (the first kMaxListedLines of each, then how many more).
inline constexpr std::size_t kMaxListedLines = 20;
std::string write_text(const FitResult& result);
// The calibration JSON (README "JSON format") with the fit and input sections, including
// the input lines of outliers and saturated readings.
std::string write_json(const FitResult& result);

// All formats, in --help order. The first is the default.
const std::vector<OutputFormat>& output_formats();
const OutputFormat* find_output_format(const std::string& name);

}  // namespace magcal_fit

#endif  // MAGCAL_APPS_MAGCAL_FIT_OUTPUT_H_
