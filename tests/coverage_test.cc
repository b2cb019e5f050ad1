#include "magcal/coverage.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>
#include <string>
#include <vector>

namespace magcal {
namespace {

constexpr double kPi = 3.14159265358979323846;

Eigen::Matrix3Xd uniform_directions(int count, std::uint64_t seed) {
  std::mt19937_64 random(seed);
  std::normal_distribution<double> normal;
  Eigen::Matrix3Xd directions(3, count);
  for (int i = 0; i < count; ++i) {
    directions.col(i) =
        Eigen::Vector3d(normal(random), normal(random), normal(random)).normalized();
  }
  return directions;
}

// The field seen while the device turns about one sensor axis only: a circle about
// `axis` at `angle_deg` from it, with a little noise (0.5 degrees) on each direction.
Eigen::Matrix3Xd sweep_about(const Eigen::Vector3d& axis, double angle_deg, int count,
                             std::uint64_t seed) {
  std::mt19937_64 random(seed);
  std::normal_distribution<double> normal(0.0, 0.5 * kPi / 180.0);
  const Eigen::Vector3d unit_axis = axis.normalized();
  const Eigen::Vector3d start =
      Eigen::AngleAxisd(angle_deg * kPi / 180.0, unit_axis.unitOrthogonal()) * unit_axis;
  Eigen::Matrix3Xd directions(3, count);
  for (int i = 0; i < count; ++i) {
    const Eigen::Vector3d on_circle =
        Eigen::AngleAxisd(2.0 * kPi * i / count, unit_axis) * start;
    directions.col(i) =
        (on_circle + Eigen::Vector3d(normal(random), normal(random), normal(random)))
            .normalized();
  }
  return directions;
}

bool contains(const std::vector<std::string>& hints, const std::string& text) {
  for (const std::string& hint : hints) {
    if (hint.find(text) != std::string::npos) return true;
  }
  return false;
}

std::string joined(const std::vector<std::string>& hints) {
  std::string text;
  for (const std::string& hint : hints) text += "[" + hint + "] ";
  return text;
}

TEST(CoverageCell, CentreRoundTrips) {
  for (const int cells : {1, 2, 3, 4, 7, 10, 50, 100, 101, 400, 1000}) {
    for (int index = 0; index < cells; ++index) {
      const Eigen::Vector3d centre = coverage_cell_centre(index, cells);
      EXPECT_NEAR(centre.norm(), 1.0, 1e-12);
      EXPECT_EQ(coverage_cell(centre, cells), index) << "cells " << cells;
    }
  }
}

TEST(CoverageCell, LongitudeSlotsAreEqual) {
  // Along each band's middle latitude the cell changes at the longitudes -pi + 2 pi j / n
  // exactly (n the band's cells): the slot is floor((longitude + pi) n / (2 pi)).
  for (const int cells : {10, 100, 1600}) {
    for (int index = 0; index < cells;) {
      const Eigen::Vector3d centre = coverage_cell_centre(index, cells);
      const double z = centre.z(), rho = std::sqrt(1.0 - z * z);
      // The band: the cells at this latitude.
      int n = 0;
      while (index + n < cells && coverage_cell_centre(index + n, cells).z() == z) ++n;
      for (int k = 0; k < 5000; ++k) {
        const double longitude = -M_PI + 2.0 * M_PI * (k + 0.5) / 5000.0;
        const double scaled = (longitude + M_PI) * n / (2.0 * M_PI);
        if (std::abs(scaled - std::round(scaled)) < 1e-9) continue;  // on a boundary
        const Eigen::Vector3d u(rho * std::cos(longitude), rho * std::sin(longitude), z);
        EXPECT_EQ(coverage_cell(u, cells), index + static_cast<int>(scaled))
            << "cells " << cells << ", longitude " << longitude;
      }
      index += n;
    }
  }
}

TEST(CoverageCell, CellsHaveEqualArea) {
  // Uniform random directions fall in equal-area cells with equal probability: Pearson's
  // chi-square over the cells then has mean (cells - 1) and sd sqrt(2 (cells - 1)). 5 sd
  // fails an equal-area partition with probability below 1e-5; a cell 10 % too large or
  // small among 100 (expected 2000 hits) adds about 100^2 / 2000 = 5 by itself, and a
  // band off by 10 % adds several hundred.
  constexpr int kDirections = 200000;
  const Eigen::Matrix3Xd directions = uniform_directions(kDirections, 41);
  for (const int cells : {2, 3, 10, 100, 400}) {
    std::vector<int> counts(cells, 0);
    for (int i = 0; i < kDirections; ++i)
      ++counts[coverage_cell(directions.col(i), cells)];
    const double expected = static_cast<double>(kDirections) / cells;
    double chi_square = 0.0;
    for (const int count : counts) chi_square += std::pow(count - expected, 2) / expected;
    const double dof = cells - 1;
    EXPECT_LT(chi_square, dof + 5.0 * std::sqrt(2.0 * dof)) << "cells " << cells;
  }
}

TEST(CoverageCell, CellsAreCompact) {
  // Cells about 20 degrees across for 100 cells: every direction lies within 25 degrees
  // of its cell's centre (a 4 pi / 100 cap has radius 11.5 degrees; corners of a
  // near-square cell reach about 1.6 times that).
  const Eigen::Matrix3Xd directions = uniform_directions(20000, 43);
  for (int i = 0; i < directions.cols(); ++i) {
    const Eigen::Vector3d centre =
        coverage_cell_centre(coverage_cell(directions.col(i), 100), 100);
    EXPECT_LT(std::acos(std::min(1.0, centre.dot(directions.col(i)))) * 180.0 / kPi,
              25.0);
  }
}

TEST(Coverage, FullSphereIsCoveredWithNoWeakAxis) {
  // 14326 uniform directions in 100 cells: about 143 per cell, P(empty cell) = e^-143.
  const Coverage coverage = compute_coverage(uniform_directions(14326, 47));
  EXPECT_EQ(coverage.cells, 100);
  EXPECT_EQ(coverage.cells_covered, 100);
  EXPECT_DOUBLE_EQ(coverage.fraction, 1.0);
  EXPECT_TRUE(coverage.weak_axes.empty());
  EXPECT_TRUE(coverage.hints.empty()) << joined(coverage.hints);
  // Spread 1 along every axis, to within sampling noise (sd about 0.01).
  EXPECT_NEAR(coverage.spread.minCoeff(), 1.0, 0.05);
  EXPECT_NEAR(coverage.spread.maxCoeff(), 1.0, 0.05);
}

TEST(Coverage, HemisphereIsHalfAndAsksToTurnUpsideDown) {
  Eigen::Matrix3Xd directions = uniform_directions(14326, 53);
  directions.row(2) = directions.row(2).cwiseAbs();
  const Coverage coverage = compute_coverage(directions);
  // The upper hemisphere holds exactly half the area; cells straddling the equator
  // (if the partition has no boundary there) are covered too. 100 cells: the equatorial
  // band is at most 20 cells, so the fraction lies in [0.5, 0.6].
  EXPECT_GE(coverage.fraction, 0.5);
  EXPECT_LE(coverage.fraction, 0.6);
  ASSERT_EQ(coverage.weak_axes.size(), 2u) << joined(coverage.hints);
  for (const Eigen::Vector3d& axis : coverage.weak_axes)
    EXPECT_NEAR(axis.z(), 0.0, 1e-12);
  EXPECT_TRUE(contains(coverage.hints, "turn the device upside down"))
      << joined(coverage.hints);
  EXPECT_TRUE(contains(coverage.hints, "-Z")) << joined(coverage.hints);
  // A uniform hemisphere's spread along Z: 3 var(z) = 3 / 12 = 0.25.
  EXPECT_NEAR(coverage.spread(0), 0.25, 0.02);
}

TEST(Coverage, SingleAxisSweepNamesTheAxis) {
  struct Case {
    Eigen::Vector3d axis;
    const char* seen;     // the axis the data turned about
    const char* missing;  // one of the axes to turn about
  };
  const Case cases[] = {
      {Eigen::Vector3d::UnitX(), "only about the X axis", "the Y axis"},
      {Eigen::Vector3d::UnitY(), "only about the Y axis", "the Z axis"},
      {-Eigen::Vector3d::UnitZ(), "only about the Z axis", "the X axis"},
  };
  for (const Case& c : cases) {
    // 60 degrees from the axis, as for a horizontal axis in a field inclined 60 degrees.
    for (const double angle : {60.0, 90.0}) {
      const Coverage coverage = compute_coverage(sweep_about(c.axis, angle, 3000, 59));
      EXPECT_TRUE(contains(coverage.hints, c.seen)) << joined(coverage.hints);
      EXPECT_TRUE(contains(coverage.hints, c.missing)) << joined(coverage.hints);
      ASSERT_EQ(coverage.weak_axes.size(), 2u);
      for (const Eigen::Vector3d& axis : coverage.weak_axes) {
        EXPECT_NEAR(axis.dot(c.axis), 0.0, 1e-12);
        EXPECT_NEAR(axis.norm(), 1.0, 1e-12);
      }
      // One circle (about 20 cells of 20 degrees, twice that where it runs along cell
      // edges) visits far fewer cells than a hemisphere's 50.
      EXPECT_LT(coverage.fraction, 0.5);
    }
  }
}

TEST(Coverage, SweepAboutAnObliqueAxisGivesPerpendicularAxes) {
  const Eigen::Vector3d axis = Eigen::Vector3d(1.0, 1.0, 0.0).normalized();
  const Coverage coverage = compute_coverage(sweep_about(axis, 80.0, 3000, 61));
  ASSERT_EQ(coverage.weak_axes.size(), 2u) << joined(coverage.hints);
  // Noise of 0.5 degrees tilts the fitted plane by well under 1 degree.
  for (const Eigen::Vector3d& weak : coverage.weak_axes)
    EXPECT_LT(std::abs(weak.dot(axis)), 0.02);
  EXPECT_TRUE(contains(coverage.hints, "only about the axis ("))
      << joined(coverage.hints);
}

TEST(Coverage, StaticDeviceAsksForEverything) {
  const Coverage coverage =
      compute_coverage(sweep_about(Eigen::Vector3d::UnitZ(), 2.0, 500, 67));
  EXPECT_EQ(coverage.weak_axes.size(), 2u);
  EXPECT_TRUE(contains(coverage.hints, "barely changed")) << joined(coverage.hints);
  EXPECT_LE(coverage.cells_covered, 2);
}

TEST(Coverage, SixSmallCapsAreLowButNotWeak) {
  // Caps of 15 degrees radius about +-X, +-Y and +-Z: the spread is the same along every
  // axis, but only about a tenth of the sphere is visited.
  Eigen::Matrix3Xd directions = uniform_directions(20000, 71);
  std::vector<int> kept;
  for (int i = 0; i < directions.cols(); ++i) {
    if (directions.col(i).cwiseAbs().maxCoeff() > std::cos(15.0 * kPi / 180.0))
      kept.push_back(i);
  }
  Eigen::Matrix3Xd caps(3, kept.size());
  for (size_t j = 0; j < kept.size(); ++j) caps.col(j) = directions.col(kept[j]);
  const Coverage coverage = compute_coverage(caps);
  EXPECT_LT(coverage.fraction, 0.5);
  EXPECT_TRUE(coverage.weak_axes.empty());
  EXPECT_TRUE(contains(coverage.hints, "turn the device through more orientations"))
      << joined(coverage.hints);
}

TEST(Coverage, IgnoresZeroAndNonFiniteColumnsAndScale) {
  Eigen::Matrix3Xd directions = 48.0 * uniform_directions(5000, 73);
  const Coverage clean = compute_coverage(directions);
  Eigen::Matrix3Xd dirty(3, 5002);
  dirty << directions, Eigen::Vector3d::Zero(), Eigen::Vector3d(NAN, 1.0, 0.0);
  const Coverage coverage = compute_coverage(dirty);
  EXPECT_EQ(coverage.counts, clean.counts);
  EXPECT_TRUE(coverage.spread.isApprox(clean.spread));
}

TEST(Coverage, TooFewSamples) {
  const Coverage coverage = compute_coverage(Eigen::Matrix3Xd(3, 0));
  EXPECT_EQ(coverage.cells_covered, 0);
  EXPECT_EQ(coverage.fraction, 0.0);
  EXPECT_EQ(coverage.weak_axes.size(), 3u);
  EXPECT_FALSE(coverage.hints.empty());
}

TEST(RawCoverage, GlitchRowsDoNotMoveTheCentre) {
  // A full tumble about an offset of 2 radii, plus 5 glitch rows 30 radii out: the
  // min/max midpoint would move 15 radii and every direction with it (coverage about
  // 10 %); about the robust centre the coverage is that of the clean samples.
  const Eigen::Vector3d offset(2.0, -1.0, 0.5);
  Eigen::Matrix3Xd raw = (uniform_directions(5000, 3)).colwise() + offset;
  const Coverage clean = compute_raw_coverage(raw);
  for (int i = 0; i < 5; ++i) raw.col(1000 * i).setConstant(30.0);
  const Coverage glitched = compute_raw_coverage(raw);
  EXPECT_GT(clean.fraction, 0.95);
  EXPECT_NEAR(glitched.fraction, clean.fraction, 0.02);
  EXPECT_TRUE(glitched.hints.empty()) << joined(glitched.hints);
}

TEST(RawCoverage, NoSamples) {
  const Coverage coverage = compute_raw_coverage(Eigen::Matrix3Xd(3, 0));
  EXPECT_EQ(coverage.fraction, 0.0);
  EXPECT_EQ(coverage.cells, CoverageOptions().cells);
}

TEST(CoverageOptions, ValidateNamesTheField) {
  std::string error;
  EXPECT_TRUE(CoverageOptions().Validate(&error)) << error;
  CoverageOptions bad;
  bad.cells = 0;
  EXPECT_FALSE(bad.Validate(&error));
  EXPECT_NE(error.find("cells"), std::string::npos);
  bad = CoverageOptions();
  bad.min_samples_per_cell = 0;
  EXPECT_FALSE(bad.Validate(&error));
  EXPECT_NE(error.find("min_samples_per_cell"), std::string::npos);
  bad = CoverageOptions();
  bad.weak_spread = -0.1;
  EXPECT_FALSE(bad.Validate(&error));
}

}  // namespace
}  // namespace magcal
