// Parameter information, covariance and the heading error it implies.
//
// Parameterisation used inside the library (raw space, see calibration.h):
//   m_i = b + M u_i + noise,  |u_i| = 1,  M symmetric positive definite,
//   theta = (b_x, b_y, b_z, M_xx, M_xy, M_xz, M_yy, M_yz, M_zz).
// The calibration is W = F M^-1 with F the field strength; b is the same.
// The latent directions u_i (2 degrees of freedom each) are nuisance parameters and are
// Schur-eliminated sample by sample.
#ifndef MAGCAL_SRC_UNCERTAINTY_H_
#define MAGCAL_SRC_UNCERTAINTY_H_

#include <Eigen/Core>

#include "magcal/calibration.h"
#include "magcal/fit.h"

namespace magcal::internal {

using Vector9d = Eigen::Matrix<double, 9, 1>;
using Matrix9d = Eigen::Matrix<double, 9, 9>;

// Fisher information of theta per unit noise variance (i.e. J^T J after eliminating the
// directions), for samples whose directions are `directions` (3 x N unit vectors), at
// (offset, shape). Multiply the inverse by sigma^2 for the covariance.
Matrix9d information_matrix(const Eigen::Vector3d& offset, const Eigen::Matrix3d& shape,
                            const Eigen::Ref<const Eigen::Matrix3Xd>& directions);

// Which theta entries a model leaves free (sphere: b and one common scale, etc.).
// Returns the 9 x k basis E such that theta = theta0 + E phi.
Eigen::MatrixXd model_basis(Model model, const Eigen::Matrix3d& shape);

// Covariance of theta = sigma^2 E (E^T I E)^-1 E^T for a model; false when the reduced
// information is singular to within min_reciprocal_condition (then *covariance is
// untouched and *reciprocal_condition says how close it was).
bool theta_covariance(const Matrix9d& information, const Eigen::MatrixXd& basis,
                      double sigma, double min_reciprocal_condition, Matrix9d* covariance,
                      double* reciprocal_condition);

// Predicted RMS angle, in degrees, between the estimated and true calibrated field
// direction, averaged over field directions uniform on the sphere, to first order in
// the parameter error with covariance `theta_covariance`.
double predicted_direction_error_deg(const Eigen::Vector3d& offset,
                                     const Eigen::Matrix3d& shape,
                                     const Matrix9d& theta_covariance);

// The same angle measured between two calibrations (truth and estimate), RMS over a
// fixed near-uniform set of directions: what the tests compare the prediction against.
double direction_error_deg(const Calibration& truth, const Calibration& estimate);

// Covariance of (b, W upper 6) as in FitSummary::covariance from that of theta, for
// W = F M^-1 with F fixed (field given) or F = det(M)^(1/3) (normalised).
Matrix9d calibration_covariance(const Eigen::Matrix3d& shape, const Matrix9d& theta_covariance,
                                bool field_given, double field_strength);

}  // namespace magcal::internal

#endif  // MAGCAL_SRC_UNCERTAINTY_H_
