#include "magcal/coverage.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "robust_statistics.h"

namespace magcal {
namespace {

constexpr double kPi = 3.14159265358979323846;
// An eigenvector within 20 degrees of a sensor axis is named after it.
const double kNamedAxisCosine = std::cos(20.0 * kPi / 180.0);

// Equal-area latitude bands (docs/coverage.md). Band k covers z in
// (z_top[k + 1], z_top[k]] and holds count[k] cells of equal longitude width, numbered
// from first[k]. Area is uniform in z on the unit sphere (Archimedes), so a band whose
// height is 2 count / cells holds cells of area exactly 4 pi / cells.
struct Partition {
  std::vector<double> z_top;  // bands + 1 entries, from 1 down to -1
  std::vector<int> first;
  std::vector<int> count;
  // Per band, the pseudo-angles (pseudo_angle()) of its count - 1 inner longitude
  // boundaries -pi + 2 pi j / count, ascending: a sample's slot is how many lie at or
  // below its own, without an atan2 per sample.
  std::vector<std::vector<double>> boundaries;
};

// A strictly increasing function of atan2(y, x) on (-pi, pi] with the same sign
// convention for a signed zero y: sign(y) (1 - x / (|x| + |y|)), in [-2, 2].
// Precondition: (x, y) != (0, 0).
double pseudo_angle(double x, double y) {
  const double p = 1.0 - x / (std::abs(x) + std::abs(y));
  return std::signbit(y) ? -p : p;
}

Partition make_partition(int cells) {
  assert(cells >= 1);
  std::vector<int> counts;
  if (cells <= 2) {
    counts.assign(cells, 1);
  } else {
    // Polar caps of one cell each; collars between them about one cell side tall, each
    // holding as many cells as its ideal area allows, rounding with carried remainder
    // (the recursive zonal partition of Leopardi 2006, one level deep).
    const double cell_area = 4.0 * kPi / cells;
    const double cap_colatitude = 2.0 * std::asin(std::sqrt(1.0 / cells));
    const double side = std::sqrt(cell_area);
    const int collars =
        std::max(1, static_cast<int>(std::lround((kPi - 2.0 * cap_colatitude) / side)));
    const double collar_height = (kPi - 2.0 * cap_colatitude) / collars;
    counts.push_back(1);
    double carry = 0.0;
    int assigned = 0;
    for (int j = 0; j < collars; ++j) {
      const double top = cap_colatitude + j * collar_height;
      const double bottom = top + collar_height;
      const double ideal = 2.0 * kPi * (std::cos(top) - std::cos(bottom)) / cell_area;
      int n = (j + 1 == collars) ? cells - 2 - assigned
                                 : static_cast<int>(std::lround(ideal + carry));
      n = std::max(n, 0);
      carry += ideal - n;
      assigned += n;
      if (n > 0) counts.push_back(n);
    }
    counts.push_back(1);
  }
  Partition partition;
  partition.z_top.push_back(1.0);
  int cumulative = 0;
  for (const int n : counts) {
    partition.first.push_back(cumulative);
    partition.count.push_back(n);
    cumulative += n;
    partition.z_top.push_back(1.0 - 2.0 * cumulative / cells);
  }
  partition.z_top.back() = -1.0;
  assert(cumulative == cells);
  for (const int n : partition.count) {
    std::vector<double> bounds;
    for (int j = 1; j < n; ++j) {
      const double longitude = -kPi + 2.0 * kPi * j / n;
      bounds.push_back(pseudo_angle(std::cos(longitude), std::sin(longitude)));
    }
    partition.boundaries.push_back(std::move(bounds));
  }
  return partition;
}

int cell_in(const Partition& partition, const Eigen::Vector3d& direction) {
  const double norm = direction.norm();
  assert(norm > 0.0 && std::isfinite(norm));
  const double z = std::clamp(direction.z() / norm, -1.0, 1.0);
  // First band whose lower boundary is below z (z_top is decreasing).
  const int bands = static_cast<int>(partition.count.size());
  int band = 0;
  int low = 0, high = bands - 1;
  while (low < high) {
    const int mid = (low + high) / 2;
    if (z > partition.z_top[mid + 1]) {
      high = mid;
    } else {
      low = mid + 1;
    }
  }
  band = low;
  const int n = partition.count[band];
  if (n == 1) return partition.first[band];
  if (direction.x() == 0.0 && direction.y() == 0.0) {
    // On the axis: atan2's convention for the signed zeros.
    const double longitude = std::atan2(direction.y(), direction.x()) + kPi;
    return partition.first[band] +
           std::clamp(static_cast<int>(longitude / (2.0 * kPi) * n), 0, n - 1);
  }
  const std::vector<double>& bounds =
      partition.boundaries[static_cast<std::size_t>(band)];
  const double p = pseudo_angle(direction.x(), direction.y());
  return partition.first[band] +
         static_cast<int>(std::upper_bound(bounds.begin(), bounds.end(), p) -
                          bounds.begin());
}

std::string percent(double fraction) {
  char text[32];
  std::snprintf(text, sizeof(text), "%.0f %%", 100.0 * fraction);
  return text;
}

// "the X axis", or "the axis (0.71, 0.71, 0.00)" when not close to a sensor axis.
std::string axis_name(const Eigen::Vector3d& axis) {
  Eigen::Index k = 0;
  const double largest = axis.cwiseAbs().maxCoeff(&k);
  if (largest >= kNamedAxisCosine) return std::string("the ") + "XYZ"[k] + " axis";
  char text[64];
  std::snprintf(text, sizeof(text), "the axis (%.2f, %.2f, %.2f)", axis.x(), axis.y(),
                axis.z());
  return text;
}

// A sensor axis name with a sign, e.g. "-Z", or a vector.
std::string signed_axis_name(const Eigen::Vector3d& axis) {
  Eigen::Index k = 0;
  const double largest = axis.cwiseAbs().maxCoeff(&k);
  if (largest >= kNamedAxisCosine) {
    return std::string(axis(k) > 0.0 ? "+" : "-") + "XYZ"[k];
  }
  char text[64];
  std::snprintf(text, sizeof(text), "(%.2f, %.2f, %.2f)", axis.x(), axis.y(), axis.z());
  return text;
}

// Two unit rotation axes perpendicular to `normal`, named sensor axes when `normal` is
// close to one, else the given fallbacks.
void perpendicular_axes(const Eigen::Vector3d& normal, const Eigen::Vector3d& fallback_a,
                        const Eigen::Vector3d& fallback_b, Eigen::Vector3d* a,
                        Eigen::Vector3d* b) {
  Eigen::Index k = 0;
  if (normal.cwiseAbs().maxCoeff(&k) >= kNamedAxisCosine) {
    *a = Eigen::Vector3d::Unit((k + 1) % 3);
    *b = Eigen::Vector3d::Unit((k + 2) % 3);
    // Keep X before Y before Z.
    if ((k + 1) % 3 > (k + 2) % 3) std::swap(*a, *b);
    return;
  }
  *a = fallback_a;
  *b = fallback_b;
}

}  // namespace

bool CoverageOptions::Validate(std::string* error) const {
  auto fail = [error](const char* why) {
    if (error != nullptr) *error = why;
    return false;
  };
  if (cells < 1) return fail("coverage cells must be at least 1");
  if (min_samples_per_cell < 1) return fail("min_samples_per_cell must be at least 1");
  for (const double fraction :
       {weak_spread, one_sided_mean, low_fraction, single_axis_ratio}) {
    if (!(fraction >= 0.0 && fraction <= 1.0)) {
      return fail("coverage thresholds must be fractions in [0, 1]");
    }
  }
  return true;
}

namespace {

// The last partition built on this thread: coverage_cell is called per sample.
const Partition& cached_partition(int cells) {
  thread_local int cached_cells = 0;
  thread_local Partition partition;
  if (cached_cells != cells) {
    partition = make_partition(cells);
    cached_cells = cells;
  }
  return partition;
}

}  // namespace

int coverage_cell(const Eigen::Vector3d& direction, int cells) {
  return cell_in(cached_partition(cells), direction);
}

Eigen::Vector3d coverage_cell_centre(int index, int cells) {
  assert(index >= 0 && index < cells);
  const Partition& partition = cached_partition(cells);
  const int bands = static_cast<int>(partition.count.size());
  int band = bands - 1;
  while (band > 0 && partition.first[band] > index) --band;
  const int n = partition.count[band];
  const bool polar_cap = n == 1 && (band == 0 || band == bands - 1) && bands > 2;
  const double z = polar_cap ? (band == 0 ? 1.0 : -1.0)
                             : 0.5 * (partition.z_top[band] + partition.z_top[band + 1]);
  const double longitude = (index - partition.first[band] + 0.5) * 2.0 * kPi / n - kPi;
  const double rho = std::sqrt(std::max(0.0, 1.0 - z * z));
  return Eigen::Vector3d(rho * std::cos(longitude), rho * std::sin(longitude), z);
}

Coverage compute_coverage(const Eigen::Ref<const Eigen::Matrix3Xd>& calibrated,
                          const CoverageOptions& options) {
  assert(options.Validate(nullptr));
  Coverage coverage;
  coverage.cells = options.cells;
  coverage.counts.assign(options.cells, 0);
  const Partition partition = make_partition(options.cells);
  for (Eigen::Index i = 0; i < calibrated.cols(); ++i) {
    const Eigen::Vector3d direction = calibrated.col(i);
    const double norm = direction.norm();
    if (!(norm > 0.0) || !std::isfinite(norm)) continue;
    ++coverage.counts[cell_in(partition, direction)];
  }
  coverage.cells_covered = static_cast<int>(
      std::count_if(coverage.counts.begin(), coverage.counts.end(),
                    [&](int count) { return count >= options.min_samples_per_cell; }));
  coverage.fraction = static_cast<double>(coverage.cells_covered) / options.cells;
  find_weak_axes(calibrated, options, &coverage);
  return coverage;
}

Coverage compute_raw_coverage(const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
                              const CoverageOptions& options) {
  if (raw.cols() == 0) return compute_coverage(raw, options);
  return compute_coverage(raw.colwise() - internal::robust_centre(raw), options);
}

void find_weak_axes(const Eigen::Ref<const Eigen::Matrix3Xd>& calibrated,
                    const CoverageOptions& options, Coverage* coverage) {
  assert(coverage != nullptr);
  coverage->weak_axes.clear();
  coverage->hints.clear();
  coverage->single_axis = false;
  coverage->rotation_axis.setZero();
  // Mean and covariance of the unit directions. 3 x covariance is the sphere-model offset
  // information per sample with the radius eliminated (docs/coverage.md).
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  Eigen::Matrix3d sum_outer = Eigen::Matrix3d::Zero();
  double used = 0.0;
  for (Eigen::Index i = 0; i < calibrated.cols(); ++i) {
    const Eigen::Vector3d direction = calibrated.col(i);
    const double norm = direction.norm();
    if (!(norm > 0.0) || !std::isfinite(norm)) continue;
    const Eigen::Vector3d unit = direction / norm;
    sum += unit;
    sum_outer.noalias() += unit * unit.transpose();
    used += 1.0;
  }
  if (used < 2.0) {
    coverage->spread.setZero();
    coverage->spread_directions.setIdentity();
    for (int k = 0; k < 3; ++k) coverage->weak_axes.push_back(Eigen::Vector3d::Unit(k));
    coverage->hints.push_back(
        "too few samples to judge coverage: turn the device through all orientations");
    return;
  }
  const Eigen::Vector3d mean = sum / used;
  const Eigen::Matrix3d covariance = sum_outer / used - mean * mean.transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(covariance);
  coverage->spread = (3.0 * eigen.eigenvalues()).cwiseMax(0.0);
  coverage->spread_directions = eigen.eigenvectors();
  const Eigen::Vector3d spread = coverage->spread;
  const Eigen::Matrix3d& axes = coverage->spread_directions;

  const int weak = static_cast<int>((spread.array() < options.weak_spread).count());
  if (weak >= 2) {
    // The directions cluster about one point (the third axis): every rotation axis
    // perpendicular to it is missing.
    const Eigen::Vector3d a = axes.col(0), b = axes.col(1);
    coverage->weak_axes = {a, b};
    coverage->hints.push_back("the field direction barely changed: rotate about " +
                              axis_name(a) + " and " + axis_name(b) +
                              " (turn the device through all orientations)");
    return;
  }
  if (weak == 1) {
    const Eigen::Vector3d normal = axes.col(0);
    Eigen::Vector3d a, b;
    perpendicular_axes(normal, axes.col(1), axes.col(2), &a, &b);
    coverage->weak_axes = {a, b};
    const double side = mean.dot(normal);
    if (spread(0) < options.single_axis_ratio * spread(1)) {
      // The directions lie on one circle: the device turned about `normal` only.
      coverage->single_axis = true;
      coverage->rotation_axis = normal;
      coverage->hints.push_back("rotate about " + axis_name(a) + " and " + axis_name(b) +
                                " too: the data turns the sensor only about " +
                                axis_name(normal));
    } else if (std::abs(side) > options.one_sided_mean) {
      const Eigen::Vector3d missing = side > 0.0 ? Eigen::Vector3d(-normal) : normal;
      const bool vertical = std::abs(normal.z()) >= kNamedAxisCosine;
      coverage->hints.push_back(
          std::string(vertical ? "turn the device upside down"
                               : "point the sensor's " + axis_name(normal).substr(4) +
                                     " the other way") +
          " (rotate 180 degrees about " + axis_name(a) + " or " + axis_name(b) +
          "): the field never pointed along " + signed_axis_name(missing));
    } else {
      coverage->hints.push_back(
          "rotate more about " + axis_name(a) + " and " + axis_name(b) +
          ": the field direction varies little along " + axis_name(normal));
    }
    return;
  }
  if (coverage->fraction < options.low_fraction && coverage->cells > 0) {
    coverage->hints.push_back("coverage " + percent(coverage->fraction) +
                              ": turn the device through more orientations");
  }
}

}  // namespace magcal
