// The live status's words (status_words.h): the terminal's line and the web page's
// figures come from them.
#include "status_words.h"

#include <gtest/gtest.h>

#include <vector>

#include "hint_words.h"
#include "magcal/coverage.h"

namespace magcal::logger {
namespace {

// A live fit with figures: RMS 0.314 uT, predicted heading error 0.071 deg.
FitSummary ALiveFit() {
  FitSummary fit;
  fit.status = FitStatus::kOk;
  fit.rms_after = 0.314;
  fit.predicted_heading_error_deg = 0.071;
  return fit;
}

// Figures in uT with the target of --until-coverage 80 and `fit`.
LiveFigures Figures(std::int64_t samples, double rate_hz, double coverage_percent,
                    const std::string& hint, const FitSummary* fit) {
  LiveFigures figures;
  figures.counts.samples = samples;
  figures.rate_hz = rate_hz;
  figures.coverage_percent = coverage_percent;
  figures.until_coverage_percent = 80.0;
  figures.coverage_hint = hint;
  figures.fit = fit;
  figures.units = "uT";
  return figures;
}

TEST(StatusWords, TheTerminalLineIsTheWordsInOrder) {
  const FitSummary fit = ALiveFit();
  LiveFigures figures = Figures(2001, 99.94, 53.4, "rotate about the X axis", &fit);
  figures.counts.seq_missing = 1;
  const StatusWords words = status_words(figures);
  EXPECT_EQ(words.samples, "2001 samples");
  EXPECT_EQ(words.coverage, "coverage 53 % of 80 %");
  EXPECT_EQ(words.heading, "heading 0.07 deg");
  EXPECT_EQ(words.line(),
            "2001 samples  99.9 Hz  lost 1  bad 0  coverage 53 % of 80 %  rms 0.31 uT  "
            "heading 0.07 deg  (rotate about the X axis)");
  figures.until_coverage_percent = 0.0;
  figures.coverage_percent = 95.0;
  figures.fit = nullptr;
  EXPECT_EQ(status_words(figures).line(),
            "2001 samples  99.9 Hz  lost 1  bad 0  coverage 95 % of 90 %");
}

TEST(StatusWords, AFitWithoutFiguresSaysWhy) {
  LiveFigures figures;
  FitSummary fit;
  fit.status = FitStatus::kIllConditioned;
  figures.fit = &fit;
  const StatusWords words = status_words(figures);
  EXPECT_EQ(words.fit, "fit: ill-conditioned");
  EXPECT_EQ(words.rms, "");
  EXPECT_EQ(words.heading, "");
  EXPECT_EQ(
      words.line(),
      "0 samples  0.0 Hz  lost 0  bad 0  coverage 0 % of 90 %  fit: ill-conditioned");
}

// The terminal's area: three lines at most, none wider than the terminal less one
// column, the coverage as a bar with its target.
TEST(StatusWords, TheTerminalAreaFitsItsColumns) {
  const FitSummary fit = ALiveFit();
  LiveFigures figures = Figures(1234, 98.46, 45.0, "turn it upside down", &fit);
  figures.elapsed_s = 75.9;
  const StatusWords words = status_words(figures);
  EXPECT_EQ(words.elapsed, "elapsed 1:15");
  EXPECT_EQ(words.bar, "[#########-------|---]");
  const std::vector<std::string> lines = words.terminal_lines(80);
  ASSERT_EQ(lines.size(), 3u);
  EXPECT_EQ(lines[0], "elapsed 1:15  1234 samples  98.5 Hz  lost 0  bad 0");
  EXPECT_EQ(
      lines[1],
      "coverage [#########-------|---] 45 % of 80 %  rms 0.31 uT  heading 0.07 deg");
  EXPECT_EQ(lines[2], "next: turn it upside down");
  for (const std::string& line : words.terminal_lines(40)) EXPECT_LE(line.size(), 39u);
  figures.coverage_hint.clear();
  EXPECT_EQ(status_words(figures).terminal_lines(80).size(), 2u);
}

// The covered cells of a coverage of these directions (coverage.h's 100 cells).
std::vector<bool> Covered(const Eigen::Matrix3Xd& directions) {
  const Coverage coverage = compute_coverage(directions);
  std::vector<bool> covered(coverage.counts.size());
  for (std::size_t i = 0; i < covered.size(); ++i) covered[i] = coverage.counts[i] > 0;
  return covered;
}

// Directions on a grid of latitude and longitude, degrees, within [lat_min, lat_max]
// about the +Z pole of the frame whose columns are `frame`.
Eigen::Matrix3Xd Directions(double lat_min, double lat_max,
                            const Eigen::Matrix3d& frame = Eigen::Matrix3d::Identity()) {
  std::vector<Eigen::Vector3d> out;
  constexpr double kDeg = 3.14159265358979323846 / 180.0;
  for (double lat = lat_min; lat <= lat_max; lat += 2.0) {
    for (double lon = -180.0; lon < 180.0; lon += 2.0) {
      out.push_back(frame * Eigen::Vector3d(std::cos(lat * kDeg) * std::cos(lon * kDeg),
                                            std::cos(lat * kDeg) * std::sin(lon * kDeg),
                                            std::sin(lat * kDeg)));
    }
  }
  Eigen::Matrix3Xd m(3, static_cast<Eigen::Index>(out.size()));
  for (std::size_t i = 0; i < out.size(); ++i)
    m.col(static_cast<Eigen::Index>(i)) = out[i];
  return m;
}

TEST(HintWords, ThePersonHoldingTheDeviceCanFollowThem) {
  // Nothing yet, or a few cells: keep turning.
  EXPECT_EQ(hint_words(std::vector<bool>(100, false)),
            "turn it slowly through every orientation");
  // The upper hemisphere only.
  EXPECT_EQ(hint_words(Covered(Directions(0.0, 90.0))), "turn it upside down");
  // Turned flat on a table, about Z only: a band about the equator.
  EXPECT_EQ(hint_words(Covered(Directions(-10.0, 10.0))), "roll it about its X axis");
  // About X only: the band's plane holds Y and Z; the least aligned with X is Y.
  Eigen::Matrix3d about_x;
  about_x << 0, 0, 1, 1, 0, 0, 0, 1, 0;  // the band's pole (the frame's Z) is X
  EXPECT_EQ(hint_words(Covered(Directions(-10.0, 10.0, about_x))),
            "roll it about its Y axis");
  // Everything but a cap about +Y.
  Eigen::Matrix3d pole_plus_y;
  pole_plus_y << 1, 0, 0, 0, 0, 1, 0, -1, 0;  // the frame's Z is +Y
  EXPECT_EQ(hint_words(Covered(Directions(-90.0, 45.0, pole_plus_y))),
            "point +Y along the field (down, north of the equator)");
  // All covered: no hint.
  EXPECT_EQ(hint_words(std::vector<bool>(100, true)), "");
}

TEST(HintWords, AHintIsHeldForItsSeconds) {
  HintHold hold(3.0);
  EXPECT_EQ(hold.update("turn it upside down", 0.0), "turn it upside down");
  EXPECT_EQ(hold.update("point +X along the field", 1.0), "turn it upside down");
  EXPECT_EQ(hold.update("point -Z along the field", 2.9), "turn it upside down");
  EXPECT_EQ(hold.update("point +X along the field", 3.0), "point +X along the field");
  EXPECT_EQ(hold.update("roll it about its X axis", 4.0), "point +X along the field");
}

}  // namespace
}  // namespace magcal::logger
