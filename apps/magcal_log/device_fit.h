// magcal_log --device-fit: the on-device calibration of a protocol 2 device
// (docs/protocol.md, docs/firmware.md). magcal_log sends 's' once samples arrive, shows
// the device's progress, sends 'e' when the session stops, reads the calibration the
// device fitted and then, with 'g', the one it stored; and compares it with its own fit
// of the same samples: the heading difference between the two (magcal/compare.h).
#ifndef MAGCAL_APPS_MAGCAL_LOG_DEVICE_FIT_H_
#define MAGCAL_APPS_MAGCAL_LOG_DEVICE_FIT_H_

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "magcal/calibration.h"
#include "magcal/fit.h"
#include "magcal/protocol.h"

namespace magcal::logger {

// A device's $CALR result, with the calibration of its $CALB and $CALW when it has one.
struct DeviceResult {
  magcal_cal_line result{};
  std::optional<Calibration> calibration;
};

// Follows what the device says about its calibration, line by line.
class DeviceFitTracker {
 public:
  // A parsed $CAL line.
  void on_calibration_line(const magcal_cal_line& line);
  // A device message (the whole "# ..." line, without its terminator).
  void on_message(std::string_view text, std::int64_t samples_logged);

  // The device acknowledged 's' ("# calibration run started ...") after this many
  // samples had been logged; -1 before that.
  std::int64_t start_sample() const { return start_sample_; }
  // The latest $CALP, if any.
  const std::optional<magcal_cal_line>& progress() const { return progress_; }
  // The answer to 'e' ($CALR,run,...) and to 'g' ($CALR,stored|compiled,...).
  const std::optional<DeviceResult>& run() const { return run_; }
  const std::optional<DeviceResult>& applied() const { return applied_; }
  // The device's sentence on the run: "calibration accepted: ..." or "calibration
  // refused, ...: <what to do>; ..." ("" until then).
  const std::string& verdict() const { return verdict_; }

 private:
  void complete();

  std::int64_t start_sample_ = -1;
  std::optional<magcal_cal_line> progress_;
  std::optional<DeviceResult> pending_;
  std::optional<magcal_cal_line> offset_;
  std::optional<DeviceResult> run_;
  std::optional<DeviceResult> applied_;
  std::string verdict_;
};

// Writes the one-byte command `command` to the port (waiting up to a second for room).
// False with *error on failure.
bool send_command(int port_fd, char command, std::string* error);

// The device's calibration against magcal_log's own fit of the same samples.
struct DeviceComparison {
  // The device's calibration: read back with 'g' when it answered, else the run's.
  std::optional<Calibration> device;
  bool stored = false;             // `device` is the one the device stored and applies
  std::optional<FitSummary> host;  // magcal_log's fit of the run's samples
  std::int64_t host_samples = 0;   // the samples logged while the run lasted
  std::optional<double> heading_difference_deg;  // when both calibrations exist
};

// `raw`: every sample logged (3 x N), then `tail`: those received after the stop. The
// device's run holds the samples from tracker.start_sample() on, as many as its result
// says it fitted (the lines in flight when 'e' was sent included); the host fits the
// same ones, with `options` as the device does: the symmetric model, no field strength.
DeviceComparison compare_with_host(const DeviceFitTracker& tracker,
                                   const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
                                   const std::vector<Eigen::Vector3f>& tail,
                                   const FitOptions& options);

}  // namespace magcal::logger

#endif  // MAGCAL_APPS_MAGCAL_LOG_DEVICE_FIT_H_
