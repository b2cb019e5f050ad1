// Algebraic ellipsoid fit: linear least squares on a general quadric, data normalised
// first (centre and scale). Initialises the geometric refinement in refine.cc.
#ifndef MAGCAL_SRC_ALGEBRAIC_FIT_H_
#define MAGCAL_SRC_ALGEBRAIC_FIT_H_

#include <string>

#include <Eigen/Core>

#include "magcal/fit.h"

namespace magcal::internal {

struct AlgebraicFit {
  // kOk, kTooFewSamples, kDegenerate or kNotEllipsoid.
  FitStatus status = FitStatus::kDegenerate;
  std::string message;
  // Ellipsoid { m : |shape^-1 (m - centre)| = 1 } with `shape` symmetric positive
  // definite: shape = M in the parameterisation m = b + M u, |u| = 1 (raw units).
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  Eigen::Matrix3d shape = Eigen::Matrix3d::Identity();
};

// Fits `model` (kSphere, kDiagonal or kSymmetric) to raw samples (3 x N).
AlgebraicFit algebraic_fit(const Eigen::Ref<const Eigen::Matrix3Xd>& raw, Model model);

// Checks the sample scatter for the degenerate cases (identical, collinear, coplanar,
// static noise). Returns kOk or kDegenerate / kTooFewSamples with a message.
FitStatus check_degenerate(const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
                           std::int64_t min_samples, std::string* message);

}  // namespace magcal::internal

#endif  // MAGCAL_SRC_ALGEBRAIC_FIT_H_
