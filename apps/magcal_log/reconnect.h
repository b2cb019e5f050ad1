// magcal_log --reconnect: when the device hangs up (a USB cable pulled by accident), the
// session waits for the port to come back by its path, reopens it and appends to the
// same CSV, with a comment line that marks the gap:
//
//   # reconnect: the port hung up at 12.345 s (device hung up (I/O error: unplugged?)),
//     2026-12-15T07:30:01Z; reopened at 15.678 s, 3.333 s later; 50 samples lost
//     (seq 299 to 350)
//
// (one line). The count is the framed sequence's gap, known with the first sample after
// the reopen, so the line is written just before that sample. A sequence that starts
// again (the device was reset: a board powered from the cable) says so, lost unknown;
// so do plain lines, which have no sequence. Give the port as a link that names the
// device, not the order it was plugged in (/dev/serial/by-id/...), since /dev/ttyACM0
// may come back as /dev/ttyACM1.
#ifndef MAGCAL_APPS_MAGCAL_LOG_RECONNECT_H_
#define MAGCAL_APPS_MAGCAL_LOG_RECONNECT_H_

#include <csignal>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>

#include "logger.h"

namespace magcal::logger {

// Opens the port again: its file descriptor, or -1 with *error saying why (the port
// missing, in use, not allowed).
using ReopenPort = std::function<int(std::string* error)>;

// Tries `reopen` every retry_s seconds until it gives a descriptor (returned), or a
// signal arrives or --duration (duration_s > 0, on the session's clock `elapsed`) runs
// out: -1 and *reason. Between tries it waits on wake_fd (may be -1), so Ctrl-C ends the
// wait at once. `notice` receives each new reason the port cannot be opened.
int wait_for_port(const ReopenPort& reopen, int wake_fd,
                  const volatile std::sig_atomic_t* signal_received, double duration_s,
                  double retry_s, const std::function<double()>& elapsed,
                  const std::function<void(const std::string&)>& notice,
                  StopReason* reason);

// One gap in the recording: when the port hung up and why, when it was reopened, and
// the sequence number of the last sample before it.
struct Gap {
  double gone_s = 0.0;                    // session clock (the CSV's t_s)
  std::string gone_utc;                   // wall clock, ISO 8601
  std::string why;                        // e.g. "device hung up (end of file)"
  std::optional<double> back_s;           // when reopened; none while waiting
  std::optional<std::uint32_t> last_seq;  // none when no framed sample came before
};

// The comment text for `gap` (without "# "), given the first sample after it (null
// when none came: the session stopped first) and the session's clock at the stop.
std::string gap_comment(const Gap& gap, const magcal_sample* next, double stop_s);

}  // namespace magcal::logger

#endif  // MAGCAL_APPS_MAGCAL_LOG_RECONNECT_H_
