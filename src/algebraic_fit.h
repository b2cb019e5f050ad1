// Algebraic ellipsoid fit: linear least squares on a general quadric, data normalised
// first (centre and scale). Initialises the geometric refinement in refine.cc.
#ifndef MAGCAL_SRC_ALGEBRAIC_FIT_H_
#define MAGCAL_SRC_ALGEBRAIC_FIT_H_

#include <Eigen/Core>
#include <cstdint>
#include <string>

#include "ellipsoid.h"
#include "magcal/fit.h"

namespace magcal::internal {

// The fitted ellipsoid { m : |shape^-1 (m - centre)| = 1 } (raw units; shape = M in
// m = b + M u, symmetric positive definite) with the fit's status: pass it wherever an
// Ellipsoid is wanted. The ellipsoid is meaningful only when status is kOk.
struct AlgebraicFit : Ellipsoid {
  // kOk, kTooFewSamples, kDegenerate or kNotEllipsoid.
  FitStatus status = FitStatus::kDegenerate;
  std::string message;
};

// Fits `model` (kSphere, kDiagonal or kSymmetric) to raw samples (3 x N).
AlgebraicFit algebraic_fit(const Eigen::Ref<const Eigen::Matrix3Xd>& raw, Model model);

// The start of fit(), robust to outliers: algebraic_fit() of `model`, then refitted
// without the samples beyond options.robust.start_trim_sigmas robust sigmas of its
// relative residual until a round trims no new sample. A few percent of outliers (an
// HMC5883L's -4096 overflow marker, a burst next to a magnet, readings inside the cloud
// of a disturbed moment) pull the quartic algebraic residual off the ellipsoid; the
// trimmed fits converge on the ellipsoid of the rest. When the quadric of all samples
// is no ellipsoid at all, the trimming starts from a sphere about the robust centre
// (robust_statistics.h). Each refit needs options.min_samples. kDegenerate when the
// samples still do not lie on the ellipsoid (median relative distance above
// options.robust.max_median_relative_residual), else algebraic_fit()'s status.
AlgebraicFit algebraic_start(const Eigen::Ref<const Eigen::Matrix3Xd>& raw, Model model,
                             const FitOptions& options);

// Checks the samples before any arithmetic that could overflow: values no magnetometer
// reads (non-finite; a typical magnitude outside kMinTypicalMagnitude..
// kMaxTypicalMagnitude; one sample kMaxMagnitudeOverTypical times the typical; most
// samples exactly zero), then the scatter's degenerate cases (identical, collinear,
// coplanar, static noise). Returns kOk, or kDegenerate / kTooFewSamples with a message;
// *sample (may be null) is the column the refusal is about, -1 when it is about all.
FitStatus check_degenerate(const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
                           std::int64_t min_samples, std::string* message,
                           std::int64_t* sample = nullptr);

// Range of typical sample magnitudes (the median of the largest absolute component)
// accepted. Magnetometer logs span about 1e-5 (tesla) to 1e5 (nanotesla, raw counts);
// 1e+-20 leaves room for any unit while keeping every square and fourth power in the
// fits far from double overflow and underflow.
inline constexpr double kMinTypicalMagnitude = 1e-20;
inline constexpr double kMaxTypicalMagnitude = 1e20;
// A sample larger than this multiple of the typical magnitude is not a field reading: a
// magnetometer's range is about 100 times the Earth's field (AK8963: 4912 uT), so 1e4
// leaves a factor of 100 for offsets and disturbances.
inline constexpr double kMaxMagnitudeOverTypical = 1e4;

}  // namespace magcal::internal

#endif  // MAGCAL_SRC_ALGEBRAIC_FIT_H_
