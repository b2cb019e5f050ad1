// magcal_log's live status in words: what the terminal's status line and the web page
// (web_server.h) both show. Made in one place, from one set of figures, so that the two
// never disagree.
#ifndef MAGCAL_APPS_MAGCAL_LOG_STATUS_WORDS_H_
#define MAGCAL_APPS_MAGCAL_LOG_STATUS_WORDS_H_

#include <string>
#include <vector>

#include "logger.h"
#include "magcal/fit.h"

namespace magcal::logger {

// The coverage target when --until-coverage is not given, %, and the coverage from which
// no hint is shown: 90 % of the cells is a full tumble by hand, and the last few cells
// are not worth a hint.
inline constexpr double kCoverageGoalPercent = 90.0;

// What the monitor knows at a status update.
struct LiveFigures {
  LineCounts counts;
  double elapsed_s = 0.0;               // since the session started
  double rate_hz = 0.0;                 // samples per second over the last two seconds
  double coverage_percent = 0.0;        // of the sphere's cells (coverage.h)
  double until_coverage_percent = 0.0;  // --until-coverage, %; 0 when not given
  std::string coverage_hint;            // hint_words.h's, held; "" when none
  const FitSummary* fit = nullptr;      // the latest live fit; null before the first
  std::string units;                    // of the samples, e.g. "uT"; may be empty
};

// Each figure as the status shows it; a field is "" when it has nothing to show.
struct StatusWords {
  std::string elapsed;   // "elapsed 1:05"
  std::string samples;   // "1234 samples"
  std::string rate;      // "98.5 Hz"
  std::string lost;      // "lost 0": samples missing from the framed sequence
  std::string bad;       // "bad 2": lines that were not samples
  std::string coverage;  // "coverage 45 % of 90 %": covered, and the target
  std::string bar;       // "[#########---------|-]": the same as a bar, the target
                         // marked '|' (the terminal's)
  std::string rms;       // "rms 0.31 uT": the live fit's residual
  std::string heading;   // "heading 0.07 deg": its predicted heading error
  std::string fit;       // "fit: ill-conditioned": a live fit without figures
  std::string device;    // "device 1500 samples 83 %": its on-device run (--device-fit)
  std::string motion;    // "tilt 12 deg static": from its accelerometer and gyroscope
                         // ($IMU lines, inertial.h)
  std::string hint;      // "rotate about the X axis": below the goal only

  // The terminal's status line: the words in the order above, two spaces apart, the
  // hint in parentheses.
  std::string line() const;
  // The terminal's status area, redrawn in place: at most three lines, each cut to
  // fit `columns` - 1 (no line wraps); the motion word ends the first line, the device
  // word (--device-fit) starts the third:
  //   elapsed 0:12  1234 samples  98.5 Hz  lost 0  bad 0
  //   coverage [#########---------|-] 45 % of 90 %  rms 0.31 uT  heading 0.07 deg
  //   next: turn it upside down
  std::vector<std::string> terminal_lines(int columns) const;
};

// The words for `figures`.
StatusWords status_words(const LiveFigures& figures);

// The target that "coverage ... of T %" names: --until-coverage, else the goal.
double coverage_target_percent(double until_coverage_percent);

}  // namespace magcal::logger

#endif  // MAGCAL_APPS_MAGCAL_LOG_STATUS_WORDS_H_
