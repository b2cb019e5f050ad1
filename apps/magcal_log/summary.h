// magcal_log's end of session: the summary on stderr and the --summary-json document.
#ifndef MAGCAL_APPS_MAGCAL_LOG_SUMMARY_H_
#define MAGCAL_APPS_MAGCAL_LOG_SUMMARY_H_

#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "device_fit.h"
#include "logger.h"
#include "magcal/coverage.h"
#include "magcal/fit.h"

namespace magcal::logger {

// What a session ended with, for the summary.
struct SessionResult {
  std::string output;  // the CSV's path
  LoggerResult logger;
  int signal_number = 0;  // the stop signal, 0 when none
  Coverage coverage;      // of every sample, about the fit's centre when it was accepted
  std::optional<FitSummary> fit;  // with --fit and at least one sample
  // With --device-fit: the device's calibration against magcal_log's fit of the same
  // samples.
  std::optional<DeviceComparison> device;
};

// The --device-fit lines on stderr: the device's verdict, where its calibration is, and
// the heading difference from magcal_log's fit of the same samples; or why there is none.
// Returns true when the device has an accepted calibration.
bool print_device_fit(const SessionResult& session);

// Samples per second over the session; 0 for an empty one.
double sample_rate_hz(const LoggerResult& result);

// The summary lines on stderr: samples, rate, why it stopped; lines by kind; sequence
// gaps; coverage.
void print_summary(const SessionResult& session);

// The --summary-json document: the counts, the stop, the coverage, the fit's status and
// figures, the device's calibration and its comparison (--device-fit), and `exit_code`.
nlohmann::json summary_json(const SessionResult& session, int exit_code);

}  // namespace magcal::logger

#endif  // MAGCAL_APPS_MAGCAL_LOG_SUMMARY_H_
