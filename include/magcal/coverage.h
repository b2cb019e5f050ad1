// How well a set of samples covers the sphere of field directions.
//
// Two measures (docs/coverage.md):
//  - the fraction of equal-area cells of the sphere that hold calibrated directions;
//  - the spread of the directions along each sensor axis, from the eigenvalues of their
//    covariance. That covariance is exactly the offset information of the sphere model
//    with the radius eliminated, per sample (docs/coverage.md), so a direction with
//    little spread is one along which the data cannot pin the offset. It is turned into
//    the rotation axes the user has not turned the device about, named in user terms.
//
// The cells: an equal-area latitude-band partition (a polar cap at each pole, bands of
// cells in between, numbered from the +Z pole down and by longitude from -180 degrees
// within a band). Every cell has area exactly 4 pi / cells.
#ifndef MAGCAL_COVERAGE_H_
#define MAGCAL_COVERAGE_H_

#include <Eigen/Core>
#include <string>
#include <vector>

namespace magcal {

struct CoverageOptions {
  // Equal-area cells on the sphere. 100 cells of about 20 degrees across: a full tumble
  // by hand fills them in a minute, and a hemisphere reads as about 50 %.
  int cells = 100;
  // A cell counts as covered with at least this many samples. 1: any visit counts.
  int min_samples_per_cell = 1;
  // A sensor direction is weakly covered when the directions' variance along it is below
  // this fraction of a full sphere's (1/3). 0.3: a uniformly covered hemisphere (0.25)
  // is flagged ("turn the device upside down"), a full tumble (1.0) is not, nor is a
  // 240-degree cap (0.56).
  double weak_spread = 0.3;
  // A weak direction counts as one-sided (the field never pointed the other way) when
  // the mean direction's component along it exceeds this. 0.3: a hemisphere has 0.5, a
  // full circle about the axis 0.
  double one_sided_mean = 0.3;
  // A weak direction whose spread is below this fraction of the next weakest means the
  // directions lie on one circle: the device turned about that direction only. 0.05: a
  // flat yaw sweep (+-20 degree tilt) gives about 0.03, a 120-degree cap 0.1.
  double single_axis_ratio = 0.05;
  // Below this covered fraction, with no weak axis, hint to turn through more
  // orientations. 0.5: about a hemisphere's worth of cells.
  double low_fraction = 0.5;

  // True when cells >= 1, min_samples_per_cell >= 1 and the fractions are in [0, 1].
  bool Validate(std::string* error) const;
};

struct Coverage {
  // Fraction of equal-area cells with at least min_samples_per_cell samples, in [0, 1].
  double fraction = 0.0;
  int cells = 0;
  int cells_covered = 0;
  // Per-cell sample counts, indexed as coverage_cell() numbers them.
  std::vector<int> counts;
  // Spread of the directions along each principal sensor direction, weakest first: the
  // eigenvalues of their covariance times 3 (1 for a uniformly covered sphere, 0 for no
  // spread at all), and the unit principal directions (sensor frame).
  Eigen::Vector3d spread = Eigen::Vector3d::Zero();
  Eigen::Matrix3d spread_directions = Eigen::Matrix3d::Identity();
  // Rotation axes (sensor frame, unit vectors) about which the data does not turn the
  // sensor enough, weakest first, each with a user hint e.g. "rotate about the X axis".
  // Empty when the spread is adequate along every direction.
  std::vector<Eigen::Vector3d> weak_axes;
  std::vector<std::string> hints;
  // The directions lie on one circle (CoverageOptions::single_axis_ratio): the device
  // turned about rotation_axis (sensor frame, unit) only, like a vehicle turning level.
  bool single_axis = false;
  Eigen::Vector3d rotation_axis = Eigen::Vector3d::Zero();
};

// Index in [0, cells) of the equal-area cell holding direction `direction` (any non-zero
// length). Preconditions: cells >= 1, direction finite and non-zero.
int coverage_cell(const Eigen::Vector3d& direction, int cells);
// Unit direction at the centre of cell `index` (mid-z, mid-longitude of the cell; the
// pole for a polar cap). coverage_cell(coverage_cell_centre(i, n), n) == i.
// Preconditions: cells >= 1, 0 <= index < cells.
Eigen::Vector3d coverage_cell_centre(int index, int cells);

// Coverage of the directions of `calibrated` (3 x N, any scale; zero or non-finite
// columns ignored): cell counts and fraction, spread, weak axes and hints (it calls
// find_weak_axes). Precondition: options.Validate() is true.
Coverage compute_coverage(const Eigen::Ref<const Eigen::Matrix3Xd>& calibrated,
                          const CoverageOptions& options = CoverageOptions());

// Coverage of raw samples (3 x N, input units) before any fit: of their directions about
// the samples' robust centre (the midpoint of the 1st and 99th percentiles on each axis,
// gross readings left out; src/robust_statistics.h), soft iron not corrected. What a
// logger can show while the calibration motion is under way; once a calibration exists,
// compute_coverage() of the calibrated samples is the coverage the fit will judge.
// Empty input gives no coverage. Precondition: options.Validate() is true.
Coverage compute_raw_coverage(const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
                              const CoverageOptions& options = CoverageOptions());

// Fills coverage->spread, spread_directions, weak_axes and hints from the directions of
// `calibrated` (as compute_coverage does; coverage->fraction is used for the low-coverage
// hint, so fill it first). With fewer than 2 usable directions every axis is weak.
void find_weak_axes(const Eigen::Ref<const Eigen::Matrix3Xd>& calibrated,
                    const CoverageOptions& options, Coverage* coverage);

}  // namespace magcal

#endif  // MAGCAL_COVERAGE_H_
