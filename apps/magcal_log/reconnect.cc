#include "reconnect.h"

#include <poll.h>
#include <unistd.h>

#include "text.h"

namespace magcal::logger {

int wait_for_port(const ReopenPort& reopen, int wake_fd,
                  const volatile std::sig_atomic_t* signal_received, double duration_s,
                  double retry_s, const std::function<double()>& elapsed,
                  const std::function<void(const std::string&)>& notice,
                  StopReason* reason) {
  std::string last_error;
  for (;;) {
    if (*signal_received != 0) {
      *reason = StopReason::kSignal;
      return -1;
    }
    double timeout_s = retry_s;
    if (duration_s > 0.0) {
      const double left = duration_s - elapsed();
      if (left <= 0.0) {
        *reason = StopReason::kDuration;
        return -1;
      }
      timeout_s = std::min(timeout_s, left);
    }
    std::string error;
    const int fd = reopen(&error);
    if (fd >= 0) return fd;
    if (error != last_error) notice(error);
    last_error = error;
    pollfd wake = {wake_fd, POLLIN, 0};
    if (poll(&wake, wake_fd >= 0 ? 1 : 0, static_cast<int>(timeout_s * 1000.0) + 1) > 0) {
      char drain[64];
      while (read(wake_fd, drain, sizeof drain) > 0) {
      }
    }
  }
}

std::string gap_comment(const Gap& gap, const magcal_sample* next, double stop_s) {
  using magcal_apps::format;
  std::string text = format("reconnect: the port hung up at %.3f s (", gap.gone_s) +
                     gap.why + "), " + gap.gone_utc;
  if (!gap.back_s.has_value()) {
    return text + format("; not back when the session stopped at %.3f s", stop_s);
  }
  text +=
      format("; reopened at %.3f s, %.3f s later", *gap.back_s, *gap.back_s - gap.gone_s);
  if (next == nullptr) return text + "; no sample after it";
  if (!next->has_seq) return text + "; plain lines: samples lost unknown";
  if (!gap.last_seq.has_value()) return text + "; no framed sample before it";
  const std::uint32_t step = next->seq - *gap.last_seq;  // wraps as the sequence does
  if (step == 0 || step > 0x80000000u) {
    return text + format(
                      "; the sequence started again (seq %u after %u): the device "
                      "was reset, samples lost unknown",
                      next->seq, *gap.last_seq);
  }
  return text +
         format("; %u samples lost (seq %u to %u)", step - 1, *gap.last_seq, next->seq);
}

}  // namespace magcal::logger
