// Robust statistics of samples and residuals: the median, a robust noise scale and one
// robust centre of raw samples. The fit, the reader's subsampler and the logger's
// monitor (through compute_raw_coverage(), coverage.h) all use these.
#ifndef MAGCAL_SRC_ROBUST_STATISTICS_H_
#define MAGCAL_SRC_ROBUST_STATISTICS_H_

#include <Eigen/Core>
#include <cstdint>
#include <vector>

namespace magcal::internal {

// 1.4826 x MAD estimates a Gaussian sigma robustly (consistency factor 1 / Phi^-1(3/4)).
inline constexpr double kMadToSigma = 1.4826;

// robust_centre()'s gross readings: samples farther than this multiple of the median
// distance from a rough centre (an HMC5883L's -4096 overflow marker, a burst next to a
// magnet). 5: well above the spread of distances on any magnetometer's ellipsoid
// (semi-axes within a factor 2.3, so with even coverage no sample is beyond 2.3 median
// distances).
inline constexpr double kGrossDistanceRatio = 5.0;

// The median (upper median for an even count) of *values, which it reorders.
// Precondition: values non-empty.
double median_in_place(std::vector<double>* values);

// kMadToSigma x the median of |values|: the noise sigma of residuals whose centre is 0
// (signed distances to a fitted surface), robust to up to half of them being outliers.
// Precondition: values non-empty.
double robust_sigma(const Eigen::Ref<const Eigen::VectorXd>& values);

// A sample-wise mask: 1 for the samples of raw (3 x N) farther from `centre` than
// `ratio` median distances, 0 for the rest. Precondition: N >= 1.
std::vector<std::uint8_t> far_samples(const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
                                      const Eigen::Vector3d& centre, double ratio);

// The robust centre of raw samples (3 x N, input units): the midpoint of the 1st and 99th
// percentiles on each axis, over the samples that are not gross readings.
//  - The percentile midpoint is what the samples' extent says, whatever the dwell: unlike
//    the median it is not pulled towards where the device lingered, nor towards the
//    visited side of a partly covered sphere; the 1 % trim ignores a few glitch rows.
//  - Gross readings are left out first, because a burst of them at one value (200
//    overflow markers in 14,326 samples is 1.4 %) would be the 1st percentile itself.
//    Gross: farther than kGrossDistanceRatio median distances from a first centre, the
//    percentile midpoint of the samples within that of the coordinate-wise median. (The
//    median alone can sit in a cluster where the device lingered, and from there the far
//    side of the sphere looks gross; the first centre is back inside the samples' shell.)
//  - When more than kMaxGrossFraction of the samples would be gross, they are not a
//    burst but a device that stayed still for most of the log: none is left out.
// Zero for no samples.
Eigen::Vector3d robust_centre(const Eigen::Ref<const Eigen::Matrix3Xd>& raw);

// The most gross readings robust_centre() leaves out, as a fraction of the samples.
// 0.05: over 100 times the glitch rate of the real logs (8 in 25,599 in hmc5843_magcal)
// and 3.5 times a burst of overflow markers that breaks the algebraic fit; a device still
// for more than 95 % of a log has no centre to find.
inline constexpr double kMaxGrossFraction = 0.05;

}  // namespace magcal::internal

#endif  // MAGCAL_SRC_ROBUST_STATISTICS_H_
