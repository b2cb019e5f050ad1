#include "status_words.h"

#include "text.h"

namespace magcal::logger {

double coverage_target_percent(double until_coverage_percent) {
  return until_coverage_percent > 0.0 ? until_coverage_percent : kCoverageGoalPercent;
}

StatusWords status_words(const LiveFigures& figures) {
  using magcal_apps::format;
  const LineCounts& c = figures.counts;
  StatusWords words;
  words.samples = format("%lld samples", static_cast<long long>(c.samples));
  words.rate = format("%.1f Hz", figures.rate_hz);
  words.lost = format("lost %lld", static_cast<long long>(c.seq_missing));
  words.bad = format("bad %lld", static_cast<long long>(c.bad_total()));
  words.coverage = format("coverage %.0f %% of %.0f %%", figures.coverage_percent,
                          coverage_target_percent(figures.until_coverage_percent));
  if (figures.fit != nullptr) {
    const FitSummary& fit = *figures.fit;
    if (fit.ok() || fit.status == FitStatus::kHeadingErrorTooLarge) {
      const std::string units = figures.units.empty() ? "" : " " + figures.units;
      words.rms = format("rms %.2f%s", fit.rms_after, units.c_str());
      words.heading = format("heading %.2f deg", fit.predicted_heading_error_deg);
    } else {
      words.fit = std::string("fit: ") + to_string(fit.status);
    }
  }
  if (c.device_samples >= 0 && c.device_cells > 0) {
    words.device =
        format("device %lld samples %lld %%", static_cast<long long>(c.device_samples),
               static_cast<long long>(100 * c.device_cells_covered / c.device_cells));
  }
  words.motion = motion_word(c.motion);
  if (figures.coverage_percent < kCoverageGoalPercent) words.hint = figures.coverage_hint;
  return words;
}

std::string StatusWords::line() const {
  std::string text;
  for (const std::string* word : {&samples, &rate, &lost, &bad, &coverage, &rms, &heading,
                                  &fit, &device, &motion}) {
    if (word->empty()) continue;
    if (!text.empty()) text += "  ";
    text += *word;
  }
  if (!hint.empty()) text += "  (" + hint + ")";
  return text;
}

}  // namespace magcal::logger
