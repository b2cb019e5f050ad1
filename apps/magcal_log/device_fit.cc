#include "device_fit.h"

#include <poll.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>

#include "logger.h"
#include "magcal/compare.h"

namespace magcal::logger {

void DeviceFitTracker::on_calibration_line(const magcal_cal_line& line) {
  switch (line.type) {
    case MAGCAL_CAL_PROGRESS:
      progress_ = line;
      return;
    case MAGCAL_CAL_RESULT:
      pending_ = DeviceResult{line, std::nullopt};
      offset_.reset();
      // Without a calibration the result is complete; with one, $CALB and $CALW follow.
      if (line.status != MAGCAL_CAL_OK) complete();
      return;
    case MAGCAL_CAL_OFFSET:
      if (pending_.has_value()) offset_ = line;
      return;
    case MAGCAL_CAL_SOFT_IRON: {
      if (!pending_.has_value() || !offset_.has_value()) return;
      const float* b = offset_->values;
      const float* w = line.values;
      Calibration calibration;
      calibration.offset = Eigen::Vector3d(b[0], b[1], b[2]);
      calibration.field_strength = b[3];
      calibration.soft_iron << w[0], w[1], w[2], w[1], w[3], w[4], w[2], w[4], w[5];
      std::string invalid;
      if (calibration.Validate(&invalid)) pending_->calibration = calibration;
      complete();
      return;
    }
  }
}

void DeviceFitTracker::complete() {
  if (pending_->result.origin == MAGCAL_CAL_FROM_RUN && !run_.has_value()) {
    run_ = std::move(pending_);
  } else {
    applied_ = std::move(pending_);
  }
  pending_.reset();
  offset_.reset();
}

void DeviceFitTracker::on_message(std::string_view text, std::int64_t samples_logged) {
  const std::size_t hash = text.find('#');
  std::string_view body = hash == std::string_view::npos ? text : text.substr(hash + 1);
  while (!body.empty() && body.front() == ' ') body.remove_prefix(1);
  if (start_sample_ < 0 && body.rfind("calibration run started", 0) == 0) {
    start_sample_ = samples_logged;
  }
  if (body.rfind("calibration accepted", 0) == 0 ||
      body.rfind("calibration refused", 0) == 0) {
    verdict_ = std::string(body);
  }
}

bool send_command(int port_fd, char command, std::string* error) {
  for (int attempt = 0; attempt < 10; ++attempt) {
    const ssize_t n = write(port_fd, &command, 1);
    if (n == 1) return true;
    if (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) {
      *error =
          std::string("sending '") + command + "' to the device: " + std::strerror(errno);
      return false;
    }
    pollfd fd = {port_fd, POLLOUT, 0};
    poll(&fd, 1, 100);
  }
  *error = std::string("sending '") + command + "' to the device: the port stays full";
  return false;
}

bool await_device_answers(int port_fd, const LoggerOptions& options,
                          const std::function<bool()>& read_available,
                          const std::function<void()>& publish,
                          const DeviceFitTracker& device, LoggerResult* result) {
  using Clock = std::chrono::steady_clock;
  bool hung_up = false;
  const auto answered = [&](char command, const std::function<bool()>& done) {
    std::string error;
    if (!send_command(port_fd, command, &error)) {
      result->device_message = error;
      return false;
    }
    const auto deadline =
        Clock::now() + std::chrono::duration_cast<Clock::duration>(
                           std::chrono::duration<double>(options.device_timeout_s));
    while (!done()) {
      const double left = std::chrono::duration<double>(deadline - Clock::now()).count();
      if (left <= 0.0) {
        result->device_message =
            std::string("the device did not answer '") + command + "' within " +
            std::to_string(static_cast<int>(options.device_timeout_s)) +
            " s (firmware without protocol 2?)";
        return false;
      }
      pollfd fd = {port_fd, POLLIN, 0};
      poll(&fd, 1, static_cast<int>(std::min(left, options.poll_period_s) * 1000.0) + 1);
      if (!read_available()) {
        hung_up = true;
        result->device_message =
            "the device hung up before answering '" + std::string(1, command) + "'";
        return false;
      }
      publish();
    }
    return true;
  };
  if (answered('e', [&] { return device.run().has_value(); })) {
    answered('g', [&] { return device.applied().has_value(); });
  }
  return !hung_up;
}

DeviceComparison compare_with_host(const DeviceFitTracker& tracker,
                                   const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
                                   const std::vector<Eigen::Vector3f>& tail,
                                   const FitOptions& options) {
  DeviceComparison comparison;
  if (tracker.applied().has_value() && tracker.applied()->calibration.has_value()) {
    comparison.device = tracker.applied()->calibration;
    comparison.stored = tracker.applied()->result.origin == MAGCAL_CAL_FROM_FLASH;
  } else if (tracker.run().has_value() && tracker.run()->calibration.has_value()) {
    comparison.device = tracker.run()->calibration;
  }
  const std::int64_t begin = tracker.start_sample();
  if (begin < 0 || begin > raw.cols() || !tracker.run().has_value()) return comparison;
  const std::int64_t available =
      raw.cols() - begin + static_cast<std::int64_t>(tail.size());
  const std::int64_t count =
      std::min<std::int64_t>(tracker.run()->result.samples, available);
  if (count <= 0) return comparison;
  Eigen::Matrix3Xd same(3, count);
  for (std::int64_t i = 0; i < count; ++i) {
    same.col(i) =
        begin + i < raw.cols()
            ? Eigen::Vector3d(raw.col(begin + i))
            : tail[static_cast<std::size_t>(begin + i - raw.cols())].cast<double>();
  }
  comparison.host_samples = count;
  comparison.host = fit(same, options);
  if (comparison.device.has_value() && comparison.host->ok()) {
    comparison.heading_difference_deg =
        heading_difference_deg(comparison.host->calibration, *comparison.device);
  }
  return comparison;
}

}  // namespace magcal::logger
