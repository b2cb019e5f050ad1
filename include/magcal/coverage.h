// How well a set of samples covers the sphere of field directions.
#ifndef MAGCAL_COVERAGE_H_
#define MAGCAL_COVERAGE_H_

#include <string>
#include <vector>

#include <Eigen/Core>

namespace magcal {

struct CoverageOptions {
  // Equal-area cells on the sphere. 100 cells of about 20 degrees across: a full tumble
  // by hand fills them in a minute, and a hemisphere reads as about 50 %.
  int cells = 100;
  // A cell counts as covered with at least this many samples. 1: any visit counts.
  int min_samples_per_cell = 1;
};

struct Coverage {
  // Fraction of equal-area cells with at least min_samples_per_cell samples, in [0, 1].
  double fraction = 0.0;
  int cells = 0;
  int cells_covered = 0;
  // Per-cell sample counts, indexed as coverage_cell() numbers them.
  std::vector<int> counts;
  // Rotation axes (sensor frame, unit vectors) about which the data does not turn the
  // sensor enough, weakest first, each with a user hint e.g. "rotate about the X axis".
  std::vector<Eigen::Vector3d> weak_axes;
  std::vector<std::string> hints;
};

// Index in [0, cells) of the equal-area cell holding unit direction `direction`.
int coverage_cell(const Eigen::Vector3d& direction, int cells);
// Unit direction at the centre of cell `index`.
Eigen::Vector3d coverage_cell_centre(int index, int cells);

// Coverage of the directions of `calibrated` (3 x N, any scale; zero columns ignored).
Coverage compute_coverage(const Eigen::Ref<const Eigen::Matrix3Xd>& calibrated,
                          const CoverageOptions& options = CoverageOptions());

}  // namespace magcal

#endif  // MAGCAL_COVERAGE_H_
