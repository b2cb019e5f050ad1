// The pseudo-terminal of magcal_sim's simulated device: the master end is what the
// device writes, the slave end is the "serial port" a reader (magcal_log) opens.
//
// Every wait here also wakes on the stop pipe (stop_signals.h) and returns early once a
// stop was requested, and handles the keys (set_keys()) while it waits: a 'q' must stop
// the device however long the reader leaves the pty full.
#ifndef MAGCAL_APPS_MAGCAL_SIM_PTY_PORT_H_
#define MAGCAL_APPS_MAGCAL_SIM_PTY_PORT_H_

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <utility>

#include "stop_signals.h"

namespace magcal::sim {

// How writes went when the reader was slow.
struct WriteStats {
  std::int64_t dropped_full = 0;  // lines dropped because the reader did not keep up
  std::int64_t waits_full = 0;    // times a write waited for room
  double longest_wait_s = 0.0;
};

class PtyPort {
 public:
  using Clock = std::chrono::steady_clock;

  // Waits end early once `signals` received a stop.
  explicit PtyPort(const magcal_apps::StopSignals* signals) : signals_(signals) {}
  ~PtyPort();
  PtyPort(const PtyPort&) = delete;
  PtyPort& operator=(const PtyPort&) = delete;

  // Opens the pair, raw from the start (nothing sent before the reader configures the
  // port is echoed or translated), the master non-blocking. With `watch_opens`, opens of
  // the slave are watched (inotify) for wait_for_reader(). False, with the failing call
  // and its reason in *error.
  bool open(bool watch_opens, std::string* error);
  // The slave's path, e.g. /dev/pts/5.
  const std::string& path() const { return path_; }

  // The keys: every wait polls *keys_fd too (when >= 0; it may change, e.g. to -1 at
  // the end of stdin) and calls `on_keys` whenever it is readable.
  void set_keys(const int* keys_fd, std::function<void()> on_keys);

  // Waits until another program opens the slave. False if stopped first.
  bool wait_for_reader();
  // What the reader writes (the commands of protocol 2) goes to `handler`; without one
  // it is discarded.
  void set_input_handler(
      std::function<void(const char* bytes, std::size_t size)> handler) {
    input_handler_ = std::move(handler);
  }
  // Sleeps until `deadline`, passing what the reader writes to the input handler. False
  // if stopped first.
  bool wait_until(Clock::time_point deadline);

  // Writes all of `bytes`. When the pty is full: with `drop_when_full` a write that finds
  // no room before its first byte is dropped (counted; returns false); otherwise it
  // waits for room (counted and timed). Once started, a line is always finished. False
  // also when stopped or on a write error.
  bool write_all(const std::string& bytes, bool drop_when_full, WriteStats* stats);

  // Closes the pty once the reader has taken everything (the kernel discards unread
  // input on hang-up): once the slave's input queue reads empty on every check for
  // 100 ms (data in flight reaches it within a scheduler tick), or after
  // `drain_timeout_s`, or on a stop. Returns the bytes left unread when the timeout
  // cut the wait short, -1 otherwise.
  int hang_up(double drain_timeout_s);

 private:
  bool stopped() const { return signals_->received() != 0; }
  int stop_fd() const { return signals_->read_fd(); }
  // poll() on the stop pipe, `fd` for `events` (when >= 0) and the keys, at most
  // `timeout_ms` (-1: no limit); handles the keys. Returns fd's revents (0 on timeout).
  short poll_with_keys(int fd, short events, int timeout_ms);

  const magcal_apps::StopSignals* signals_;
  int master_ = -1;
  int slave_ = -1;
  int inotify_ = -1;
  std::string path_;
  const int* keys_fd_ = nullptr;
  std::function<void()> on_keys_;
  std::function<void(const char*, std::size_t)> input_handler_;
};

}  // namespace magcal::sim

#endif  // MAGCAL_APPS_MAGCAL_SIM_PTY_PORT_H_
