#include "status_words.h"

#include <algorithm>
#include <cmath>
#include <initializer_list>

#include "text.h"

namespace magcal::logger {

double coverage_target_percent(double until_coverage_percent) {
  return until_coverage_percent > 0.0 ? until_coverage_percent : kCoverageGoalPercent;
}

namespace {

// kBarCells characters of '#' (covered) and '-', the target's cell a '|' unless covered.
std::string coverage_bar(double percent, double target_percent) {
  constexpr int kBarCells = 20;
  const int full = static_cast<int>(std::lround(percent / 100.0 * kBarCells));
  const int target = std::min(
      kBarCells - 1, static_cast<int>(std::lround(target_percent / 100.0 * kBarCells)));
  std::string bar = "[";
  for (int i = 0; i < kBarCells; ++i) {
    bar += i < full ? '#' : (i == target ? '|' : '-');
  }
  return bar + "]";
}

// `words`, two spaces apart, the empty ones left out.
std::string join(std::initializer_list<const std::string*> words) {
  std::string text;
  for (const std::string* word : words) {
    if (word->empty()) continue;
    if (!text.empty()) text += "  ";
    text += *word;
  }
  return text;
}

}  // namespace

StatusWords status_words(const LiveFigures& figures) {
  using magcal_apps::format;
  const LineCounts& c = figures.counts;
  StatusWords words;
  const long long elapsed = static_cast<long long>(figures.elapsed_s);
  words.elapsed = format("elapsed %lld:%02lld", elapsed / 60, elapsed % 60);
  words.samples = format("%lld samples", static_cast<long long>(c.samples));
  words.rate = format("%.1f Hz", figures.rate_hz);
  words.lost = format("lost %lld", static_cast<long long>(c.seq_missing));
  words.bad = format("bad %lld", static_cast<long long>(c.bad_total()));
  words.coverage = format("coverage %.0f %% of %.0f %%", figures.coverage_percent,
                          coverage_target_percent(figures.until_coverage_percent));
  words.bar = coverage_bar(figures.coverage_percent,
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
  std::string text = join(
      {&samples, &rate, &lost, &bad, &coverage, &rms, &heading, &fit, &device, &motion});
  if (!hint.empty()) text += "  (" + hint + ")";
  return text;
}

std::vector<std::string> StatusWords::terminal_lines(int columns) const {
  // "coverage 45 % of 90 %" with the bar after its first word.
  const std::string covered =
      coverage.empty() ? "" : "coverage " + bar + coverage.substr(coverage.find(' '));
  const std::string next = hint.empty() ? "" : "next: " + hint;
  std::vector<std::string> lines = {
      join({&elapsed, &samples, &rate, &lost, &bad, &motion}),
      join({&covered, &rms, &heading, &fit})};
  const std::string third = join({&device, &next});
  if (!third.empty()) lines.push_back(third);
  const std::size_t width = static_cast<std::size_t>(std::max(columns, 2) - 1);
  for (std::string& line : lines) {
    if (line.size() > width) line.resize(width);
  }
  return lines;
}

}  // namespace magcal::logger
