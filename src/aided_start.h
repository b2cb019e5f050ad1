// What the sensor-aided fits of fit(const Samples&) (the accelerometer's,
// gravity_choice.h; the gyroscope's, gyro_choice.h) take from the magnitude-only fit:
// their start, the samples' weights, and the conversion of their covariance to the
// theta of ellipsoid.h that the heading figures read.
#ifndef MAGCAL_SRC_AIDED_START_H_
#define MAGCAL_SRC_AIDED_START_H_

#include <Eigen/Core>
#include <optional>

#include "ellipsoid.h"
#include "magcal/fit.h"

namespace magcal::internal {

// The magnitude-only calibration when there is a usable one (kOk, or refused on its
// quality figures), else the algebraic start (symmetric, else sphere); none when even
// that fails.
std::optional<Ellipsoid> joint_start(const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
                                     const FitSummary& magnitude_only,
                                     const FitOptions& options);

// The direction balance of the start's directions (or 1 with Weighting::kTime), 0 where
// the magnitude-only fit left a sample out (outliers, saturated samples).
Eigen::VectorXd joint_weights(const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
                              const Ellipsoid& start, const FitSummary& magnitude_only,
                              const FitOptions& options);

// Covariance of theta (b, M upper 6; ellipsoid.h) at unit field from a covariance whose
// first 9 rows are (b, W upper 6), W = M^-1 at unit field: dM = -M dW M.
Matrix9d theta_covariance_of(const Eigen::MatrixXd& joint, const Eigen::Matrix3d& shape);

// An aided fit's (b, W at unit field) as summary's calibration, in the conventions of
// the magnitude-only one (W = F M^-1 with the given field strength, else det W = 1; the
// options' units), and summary's RMS of |h| after it over raw.
void set_aided_calibration(const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
                           const Eigen::Vector3d& offset,
                           const Eigen::Matrix3d& soft_iron, const FitOptions& options,
                           FitSummary* summary);

// The calibrated directions of raw under (b, W), zero where a weight is not positive
// (the samples the magnitude-only fit left out), for the coverage and the heading forms.
Eigen::Matrix3Xd aided_directions(const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
                                  const Eigen::Vector3d& offset,
                                  const Eigen::Matrix3d& soft_iron,
                                  const Eigen::VectorXd& weights);

}  // namespace magcal::internal

#endif  // MAGCAL_SRC_AIDED_START_H_
