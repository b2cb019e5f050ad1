// magcal_log's live status: a thread of its own that keeps a copy of every sample, works
// out the coverage of the sphere and, once there are enough samples, a fit, and draws
// the status line on stderr. The reading thread only hands it samples (one short lock
// per chunk read) and never waits for a fit or for the terminal.
#ifndef MAGCAL_APPS_MAGCAL_LOG_MONITOR_H_
#define MAGCAL_APPS_MAGCAL_LOG_MONITOR_H_

#include <Eigen/Core>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "hint_words.h"
#include "logger.h"
#include "magcal/coverage.h"
#include "magcal/fit.h"
#include "status_words.h"

namespace magcal::logger {

// What a live view (web_server.h) receives at each status update, on the monitor's
// thread. The pointers are valid during the call only.
struct LiveSnapshot {
  StatusWords words;  // the terminal's words (status_words.h)
  double rate_hz = 0.0;
  double coverage_percent = 0.0;
  double coverage_target_percent = 0.0;
  // Every sample so far, device units; those from first_new on arrived since the last
  // snapshot.
  const std::vector<Eigen::Vector3f>* samples = nullptr;
  std::size_t first_new = 0;
  const FitSummary* fit = nullptr;     // the latest live fit; null before the first
  const Coverage* coverage = nullptr;  // the coverage the words give (cell counts)
};

enum class StatusStyle {
  kTty,    // an area of up to three lines redrawn in place (cursor up, erase below),
           // each cut to the terminal's width
  kPlain,  // a line of its own every plain_period_s
  kNone,   // device messages and --verbose reports only
};

struct MonitorOptions {
  StatusStyle style = StatusStyle::kPlain;
  // Redraw period on a terminal, seconds: "a few times a second". Also how often the
  // coverage is updated for --until-coverage, whatever the style.
  double tty_period_s = 0.25;
  // Period of the plain status line when stderr is not a terminal, seconds.
  double plain_period_s = 5.0;
  // The live fit runs at most this often, seconds, and at most 10 % of the time (it
  // waits 10 x its own last duration), so it cannot starve the redraws.
  double fit_period_s = 2.0;
  // No live fit below this many samples: fewer than this, collected by hand in a few
  // seconds, cover too little of the sphere for the figures to mean anything.
  std::int64_t min_fit_samples = 200;
  // The live fit uses at most this many samples, evenly spaced in time: enough for
  // figures good to a few per cent, and a fit of them takes tens of milliseconds.
  std::int64_t max_fit_samples = 2000;
  // Wake the reader (write a byte to wake_fd) once coverage reaches this, in %; 0: never.
  double until_coverage_percent = 0.0;
  // The live fit's options. With on_poor_quality = kWarn (magcal_log's) a fit whose
  // heading error is above max_heading_error_deg is shown as usable; one below
  // min_coverage is kIllConditioned either way.
  FitOptions fit;
  CoverageOptions coverage;
  std::string units;  // shown after the RMS, e.g. "uT"; may be empty
  int wake_fd = -1;
  // Called on the monitor's thread at each status update (every tty_period_s, whatever
  // the style) and once more when it stops; may be empty. Must not block for long.
  std::function<void(const LiveSnapshot&)> on_update;
};

class Monitor {
 public:
  explicit Monitor(MonitorOptions options);
  ~Monitor();
  Monitor(const Monitor&) = delete;
  Monitor& operator=(const Monitor&) = delete;

  void start();
  // Prints what is still queued, clears the status line, joins the thread.
  void stop();

  // Reading thread: new samples since the last call and the current counts.
  void add(const std::vector<Eigen::Vector3f>& samples, const LineCounts& counts,
           double elapsed_s);
  // Any thread: a line for stderr, printed in order above the status line.
  void post(std::string message);

  bool coverage_reached() const { return coverage_reached_.load(); }

  // After stop(): every sample received, 3 x N, device units.
  Eigen::Matrix3Xd samples() const;

  // Coverage of `raw`: of the calibrated directions when a calibration is given, else
  // of the directions about the samples' robust centre (compute_raw_coverage()). What
  // the status line, --until-coverage and the summary show.
  static Coverage coverage_of(const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
                              const Calibration* calibration,
                              const CoverageOptions& options);

 private:
  using Clock = std::chrono::steady_clock;

  void run();
  void update_coverage();
  void update_fit();
  LiveFigures figures() const;
  void publish();
  void write_stderr(const std::string& text);
  // The escapes that erase the status area drawn last (none when none is), so that the
  // next text starts where its first line did.
  std::string erase_area();
  void draw_area();

  MonitorOptions options_;
  std::thread thread_;

  // Shared with the reading thread, under mutex_.
  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::vector<Eigen::Vector3f> incoming_;
  std::vector<std::string> messages_;
  LineCounts counts_;
  double elapsed_s_ = 0.0;
  bool stopping_ = false;

  // The monitor thread's own state.
  std::vector<Eigen::Vector3f> all_;
  LineCounts shown_counts_;
  double coverage_percent_ = 0.0;
  std::string coverage_hint_;
  Coverage coverage_;
  std::size_t published_ = 0;  // samples already in a LiveSnapshot
  std::optional<FitSummary> fit_;
  Clock::time_point next_fit_;
  Clock::time_point next_coverage_;
  std::deque<std::pair<Clock::time_point, std::int64_t>> rate_history_;
  double rate_hz_ = 0.0;
  int area_lines_ = 0;  // lines of the status area on the terminal now
  HintHold hint_hold_;
  Clock::time_point start_ = Clock::now();
  std::atomic<bool> coverage_reached_{false};
};

}  // namespace magcal::logger

#endif  // MAGCAL_APPS_MAGCAL_LOG_MONITOR_H_
