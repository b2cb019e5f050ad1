#include "summary.h"

#include <cstdio>
#include <cstring>

#include "cli.h"

namespace magcal::logger {

double sample_rate_hz(const LoggerResult& result) {
  return result.elapsed_s > 0.0
             ? static_cast<double>(result.counts.samples) / result.elapsed_s
             : 0.0;
}

void print_summary(const SessionResult& session) {
  const LoggerResult& result = session.logger;
  const LineCounts& counts = result.counts;
  std::string stop_text =
      result.message.empty() ? to_string(result.reason) : result.message;
  if (result.reason == StopReason::kSignal) {
    stop_text += std::string(" (") + strsignal(session.signal_number) + ")";
  }
  const char* name = magcal_apps::program_name();
  std::fprintf(stderr,
               "%s: %lld samples in %.1f s (%.1f Hz) to %s; stopped: %s\n"
               "  lines %lld: bad %lld (%s), device messages %lld, empty %lld\n",
               name, static_cast<long long>(counts.samples), result.elapsed_s,
               sample_rate_hz(result), session.output.c_str(), stop_text.c_str(),
               static_cast<long long>(counts.lines),
               static_cast<long long>(counts.bad_total()), counts.bad_text().c_str(),
               static_cast<long long>(counts.messages),
               static_cast<long long>(counts.empty));
  if (counts.seq_missing > 0 || counts.seq_restarts > 0) {
    const std::string restarts =
        counts.seq_restarts > 0 ? ", " + std::to_string(counts.seq_restarts) + " restarts"
                                : "";
    std::fprintf(
        stderr,
        "  sequence: %lld sample%s missing in %lld gap%s (dropped or corrupted on the "
        "wire)%s\n",
        static_cast<long long>(counts.seq_missing), counts.seq_missing == 1 ? "" : "s",
        static_cast<long long>(counts.seq_gaps), counts.seq_gaps == 1 ? "" : "s",
        restarts.c_str());
  } else {
    std::fprintf(stderr, "  sequence: no samples missing\n");
  }
  if (counts.reconnects > 0) {
    std::fprintf(stderr,
                 "  reconnected %lld time%s (--reconnect): each gap is a comment line in "
                 "the CSV\n",
                 static_cast<long long>(counts.reconnects),
                 counts.reconnects == 1 ? "" : "s");
  }
  if (counts.inertial_samples > 0 || counts.inertial_unclaimed > 0) {
    const std::string unclaimed = counts.inertial_unclaimed > 0
                                      ? ", " + std::to_string(counts.inertial_unclaimed) +
                                            " $IMU lines without a sample"
                                      : "";
    std::fprintf(
        stderr,
        "  accelerometer and gyroscope: %lld of %lld samples (columns acc_*_mps2, "
        "gyr_*_radps)%s\n",
        static_cast<long long>(counts.inertial_samples),
        static_cast<long long>(counts.samples), unclaimed.c_str());
  }
  const Coverage& coverage = session.coverage;
  std::fprintf(stderr, "  coverage %.0f %% of the sphere%s%s\n",
               100.0 * coverage.fraction, coverage.hints.empty() ? "" : "; ",
               coverage.hints.empty() ? "" : coverage.hints.front().c_str());
}

bool print_device_fit(const SessionResult& session) {
  const LoggerResult& result = session.logger;
  const DeviceFitTracker& device = result.device;
  const char* name = magcal_apps::program_name();
  const bool accepted =
      device.run().has_value() && device.run()->result.status == MAGCAL_CAL_OK;
  if (!device.run().has_value()) {
    std::fprintf(stderr, "%s: no calibration from the device: %s\n", name,
                 result.device_message.empty() ? "'e' was not sent (the device hung up)"
                                               : result.device_message.c_str());
    return false;
  }
  if (!accepted) {
    std::fprintf(stderr, "%s: the device refused its calibration (%s)%s%s\n", name,
                 magcal_cal_status_name(device.run()->result.status),
                 device.verdict().empty() ? "" : ": ", device.verdict().c_str());
    return false;
  }
  const DeviceComparison& c = *session.device;
  std::string where = c.stored ? "stored in its flash and applied"
                               : "fitted, but not read back as stored";
  if (!result.device_message.empty()) where += " (" + result.device_message + ")";
  std::fprintf(stderr,
               "%s: device calibration %s: predicted heading error %.3f deg RMS\n", name,
               where.c_str(), device.run()->result.heading_error_deg);
  if (c.heading_difference_deg.has_value()) {
    std::fprintf(stderr,
                 "  heading difference from %s's fit of the same %lld samples: %.4f deg "
                 "RMS (its predicted heading error %.3f deg)\n",
                 name, static_cast<long long>(c.host_samples), *c.heading_difference_deg,
                 c.host->predicted_heading_error_deg);
  } else if (c.host.has_value()) {
    std::fprintf(stderr, "  no comparison: %s's fit of the same %lld samples: %s\n", name,
                 static_cast<long long>(c.host_samples), c.host->message.c_str());
  } else {
    std::fprintf(stderr,
                 "  no comparison: the device did not say when its run started\n");
  }
  return true;
}

namespace {

nlohmann::json device_json(const SessionResult& session) {
  const DeviceFitTracker& device = session.logger.device;
  nlohmann::json json;
  json["answered"] = device.run().has_value();
  json["message"] = session.logger.device_message;
  json["verdict"] = device.verdict();
  if (device.run().has_value()) {
    const magcal_cal_line& r = device.run()->result;
    json["status"] = magcal_cal_status_name(r.status);
    json["samples"] = r.samples;
    json["coverage_percent"] = r.cells > 0 ? 100.0 * r.cells_covered / r.cells : 0.0;
    json["predicted_heading_error_deg"] = r.heading_error_deg;
  }
  if (session.device.has_value()) {
    const DeviceComparison& c = *session.device;
    json["stored"] = c.stored;
    if (c.device.has_value()) {
      const Calibration& d = *c.device;
      json["calibration"] = {
          {"offset", {d.offset.x(), d.offset.y(), d.offset.z()}},
          {"soft_iron",
           {{d.soft_iron(0, 0), d.soft_iron(0, 1), d.soft_iron(0, 2)},
            {d.soft_iron(1, 0), d.soft_iron(1, 1), d.soft_iron(1, 2)},
            {d.soft_iron(2, 0), d.soft_iron(2, 1), d.soft_iron(2, 2)}}},
          {"field_strength", d.field_strength}};
    }
    json["host_samples"] = c.host_samples;
    if (c.host.has_value()) {
      json["host_status"] = to_string(c.host->status);
      json["host_predicted_heading_error_deg"] = c.host->predicted_heading_error_deg;
    }
    if (c.heading_difference_deg.has_value()) {
      json["heading_difference_deg"] = *c.heading_difference_deg;
    }
  }
  return json;
}

}  // namespace

nlohmann::json summary_json(const SessionResult& session, int exit_code) {
  const LoggerResult& result = session.logger;
  const LineCounts& counts = result.counts;
  nlohmann::json json;
  json["output"] = session.output;
  json["samples"] = counts.samples;
  json["lines"] = counts.lines;
  json["bytes"] = counts.bytes;
  json["messages"] = counts.messages;
  json["empty"] = counts.empty;
  json["bad_total"] = counts.bad_total();
  nlohmann::json bad = nlohmann::json::object();
  for (int i = 0; i < static_cast<int>(BadReason::kCount); ++i) {
    bad[to_string(static_cast<BadReason>(i))] = counts.bad[i];
  }
  json["bad"] = bad;
  json["inertial_samples"] = counts.inertial_samples;
  json["inertial_unclaimed"] = counts.inertial_unclaimed;
  json["seq_missing"] = counts.seq_missing;
  json["seq_gaps"] = counts.seq_gaps;
  json["seq_restarts"] = counts.seq_restarts;
  json["reconnects"] = counts.reconnects;
  json["elapsed_s"] = result.elapsed_s;
  json["rate_hz"] = sample_rate_hz(result);
  json["stop"] = to_string(result.reason);
  json["stop_message"] = result.message;
  json["coverage_percent"] = 100.0 * session.coverage.fraction;
  if (session.fit.has_value()) {
    json["fit"] = {
        {"status", to_string(session.fit->status)},
        {"rms_after", session.fit->rms_after},
        {"predicted_heading_error_deg", session.fit->predicted_heading_error_deg}};
  }
  if (session.device.has_value() || session.logger.device_end_sample >= 0) {
    json["device_fit"] = device_json(session);
  }
  json["exit_code"] = exit_code;
  return json;
}

}  // namespace magcal::logger
