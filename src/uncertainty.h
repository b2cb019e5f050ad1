// Parameter information, covariance and the heading error it implies.
//
// In the parameterisation of ellipsoid.h (raw space, see calibration.h):
//   m_i = b + M u_i + noise,  |u_i| = 1,  M symmetric positive definite,
//   theta = (b_x, b_y, b_z, M_xx, M_xy, M_xz, M_yy, M_yz, M_zz),
// and the calibration W = F M^-1 with F the field strength; b is the same.
// The latent directions u_i (2 degrees of freedom each) are nuisance parameters and are
// Schur-eliminated sample by sample. docs/bound.md derives every formula here.
//
// Nothing here needs Ceres: the Jacobians are written by hand and
// tests/uncertainty_test.cc checks them against automatic differentiation of the
// latent-form residual.
#ifndef MAGCAL_SRC_UNCERTAINTY_H_
#define MAGCAL_SRC_UNCERTAINTY_H_

#include <Eigen/Core>

#include "ellipsoid.h"
#include "gram_sum.h"
#include "magcal/calibration.h"
#include "magcal/fit.h"

namespace magcal::internal {

// Number of points of the near-uniform (Fibonacci) direction set used to average over the
// sphere of field directions. 2000 points: the RMS over them differs from the exact
// sphere average by well under 0.1 % for the smooth integrands used here.
inline constexpr int kSphereAverageDirections = 2000;
// Rows per matrix product of the direction error's sums (add_direction_error_rows()).
inline constexpr int kDirectionRowChunk = 256;

// `count` unit vectors (3 x count) on a Fibonacci spiral: near-uniform on the sphere,
// deterministic. Precondition: count >= 1.
Eigen::Matrix3Xd fibonacci_sphere(int count);

// Fisher information of theta per unit noise variance (i.e. J^T J after eliminating the
// directions), for samples whose directions are `directions` (3 x N unit vectors), at
// (offset, shape). Multiply the inverse by sigma^2 for the covariance.
// The offset does not enter (the residual is linear in b); it is kept for symmetry with
// the other functions. Columns that are zero or not finite are skipped. O(N), no
// allocation per sample. Precondition: shape symmetric positive definite.
Matrix9d information_matrix(const Eigen::Vector3d& offset, const Eigen::Matrix3d& shape,
                            const Eigen::Ref<const Eigen::Matrix3Xd>& directions);
// The same with a non-negative weight per sample (e.g. the robust loss's weights, or 0 to
// leave a sample out). Precondition: weights.size() == directions.cols().
Matrix9d information_matrix(const Eigen::Vector3d& offset, const Eigen::Matrix3d& shape,
                            const Eigen::Ref<const Eigen::Matrix3Xd>& directions,
                            const Eigen::Ref<const Eigen::VectorXd>& weights);

// Covariance of theta = sigma^2 E (E^T I E)^-1 E^T for a model; false when the reduced
// information is singular to within min_reciprocal_condition (then *covariance is
// untouched and *reciprocal_condition says how close it was).
// The reciprocal condition is that of D E^T I E D with D scaling each free parameter to
// unit information (Jacobi scaling), so it measures the correlation between parameters,
// not their units: lambda_min / lambda_max of the parameters' correlation-like matrix.
// Non-finite information gives false with *reciprocal_condition = 0.
bool theta_covariance(const Matrix9d& information, const Eigen::MatrixXd& basis,
                      double sigma, double min_reciprocal_condition, Matrix9d* covariance,
                      double* reciprocal_condition);

// v = G(u)^T k for a unit k perpendicular to u: to first order the calibrated direction
// at u turns by v . dtheta along k. G(u) = P_u M^-1 [I3, S(u)] (S = shape_jacobian(),
// ellipsoid.h), so v = [I3, S(u)]^T M^-1 k.
Vector9d direction_sensitivity(const Eigen::Matrix3d& shape_inverse,
                               const Eigen::Vector3d& u, const Eigen::Vector3d& k);

// The two rows G(u)^T a and G(u)^T b, times scale, for a, b spanning the plane
// perpendicular to u: their outer products sum to G(u)^T G(u) scale^2, the direction
// error's form at u (`sum` chunked as GramSum, gram_sum.h).
void add_direction_error_rows(const Eigen::Matrix3d& shape_inverse,
                              const Eigen::Vector3d& u, double scale,
                              GramSum<9, kDirectionRowChunk>* sum);

// Q (9 x 9, rad^2 per unit theta^2) such that, to first order, the squared angle between
// estimated and true calibrated direction averaged over field directions uniform on the
// sphere is dtheta^T Q dtheta: the mean of G(u)^T G(u) over the kSphereAverageDirections
// directions. Depends on the shape only. See docs/bound.md.
Matrix9d direction_error_quadratic_form(const Eigen::Matrix3d& shape);

// Predicted RMS angle, in degrees, between the estimated and true calibrated field
// direction, averaged over field directions uniform on the sphere, to first order in
// the parameter error with covariance `theta_covariance`: sqrt(trace(Q Sigma)).
// The offset does not enter to first order.
double predicted_direction_error_deg(const Eigen::Vector3d& offset,
                                     const Eigen::Matrix3d& shape,
                                     const Matrix9d& theta_covariance);

// The same angle measured between two calibrations (truth and estimate), RMS over a
// fixed near-uniform set of directions: what the tests compare the prediction against.
// For each direction u the raw sample is m = b + F W^-1 u (truth), and the angle is that
// between u and estimate.apply(m). Degrees.
double direction_error_deg(const Calibration& truth, const Calibration& estimate);

// d(b, W upper 6)/d(theta) for W = F M^-1 with F fixed (field_given) or
// F = det(M)^(1/3) (normalised): 9 x 9.
Matrix9d calibration_jacobian(const Eigen::Matrix3d& shape, bool field_given,
                              double field_strength);

// Covariance of (b, W upper 6) as in FitSummary::covariance from that of theta, for
// W = F M^-1 with F fixed (field given) or F = det(M)^(1/3) (normalised): the delta
// method, K Sigma K^T with K = calibration_jacobian(). field_strength is ignored when
// field_given is false.
Matrix9d calibration_covariance(const Eigen::Matrix3d& shape,
                                const Matrix9d& theta_covariance, bool field_given,
                                double field_strength);

}  // namespace magcal::internal

#endif  // MAGCAL_SRC_UNCERTAINTY_H_
