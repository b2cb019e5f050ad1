// The raw-space ellipsoid, the one parameter layout of the models, and the conversions
// between an ellipsoid and a calibration. This is the only place that writes
// W = F M^-1; M = F W^-1 is Calibration::ellipsoid_shape() (calibration.h), public.
//
// Model (calibration.h states it for users): the raw samples lie near the ellipsoid
//   m = b + M u,  |u| = 1,  M symmetric positive definite (raw units),
// and the calibration h = W (m - b) with W = F M^-1 maps it onto the sphere |h| = F
// (b is the same offset in both).
//
// Parameters. The upper-triangle order (xx, xy, xz, yy, yz, zz) holds throughout.
//   theta     = (b_x, b_y, b_z, M_xx, M_xy, M_xz, M_yy, M_yz, M_zz): 9 entries, every
//               model's point in the symmetric model's space (uncertainty.h).
//   A model's own parameters phi (what refine.cc hands Ceres):
//     sphere    (b_x, b_y, b_z, r)                     M = r I          4 parameters
//     diagonal  (b_x, b_y, b_z, M_xx, M_yy, M_zz)                       6 parameters
//     symmetric theta                                                   9 parameters
//   model_basis() is d theta / d phi, so the covariance of a model's phi maps to theta.
#ifndef MAGCAL_SRC_ELLIPSOID_H_
#define MAGCAL_SRC_ELLIPSOID_H_

#include <Eigen/Core>

#include "magcal/calibration.h"
#include "magcal/fit.h"

namespace magcal::internal {

using Vector6d = Eigen::Matrix<double, 6, 1>;
using Vector9d = Eigen::Matrix<double, 9, 1>;
using Matrix9d = Eigen::Matrix<double, 9, 9>;

// { m : |shape^-1 (m - centre)| = 1 }, shape = M symmetric positive definite.
struct Ellipsoid {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  Eigen::Matrix3d shape = Eigen::Matrix3d::Identity();
};

// The point of an ellipsoid closest to a sample.
struct ClosestPoint {
  Eigen::Vector3d direction;  // u*: the point is centre + shape u*, |u*| = 1
  Eigen::Vector3d normal;     // outward unit normal there
  double signed_distance;     // normal . (m - point): > 0 outside, raw units
};

// Closest-point solver for one ellipsoid; the eigendecomposition is done once.
class EllipsoidProjector {
 public:
  // Precondition: ellipsoid.shape symmetric positive definite (check valid()).
  explicit EllipsoidProjector(const Ellipsoid& ellipsoid);
  // False when the shape is not positive definite or not finite.
  bool valid() const { return valid_; }
  // With `multiplier` non-null, the solver starts from *multiplier when it is finite (the
  // value a previous projection of the same sample onto a nearby ellipsoid left there:
  // Newton then needs a step or two instead of four) and leaves its solution there.
  ClosestPoint project(const Eigen::Vector3d& raw, double* multiplier = nullptr) const;

 private:
  Eigen::Vector3d centre_;
  Eigen::Matrix3d axes_;       // V, columns = principal axes
  Eigen::Vector3d semi_axes_;  // a, shape = V diag(a) V^T
  bool valid_ = false;
};

// Signed distances (N) and closest-point directions u* (3 x N) of every sample; either
// output may be null. False when the ellipsoid is invalid. With threads > 1 a large N is
// split between that many threads (at most 2; the same result, sample by sample).
bool project_all(const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
                 const Ellipsoid& ellipsoid, Eigen::VectorXd* distances,
                 Eigen::Matrix3Xd* directions, int threads = 1);

// The number of parameters phi of a model: 4, 6 or 9 (kAuto counts as symmetric).
constexpr int parameter_count(Model model) {
  return model == Model::kSphere ? 4 : model == Model::kDiagonal ? 6 : 9;
}

// M from a model's parameters phi (the entries after the 3 offsets), for any scalar type
// (refine.cc differentiates it automatically).
template <typename T>
Eigen::Matrix<T, 3, 3> shape_from_parameters(Model model, const T* phi) {
  Eigen::Matrix<T, 3, 3> m = Eigen::Matrix<T, 3, 3>::Zero();
  if (model == Model::kSphere) {
    m(0, 0) = m(1, 1) = m(2, 2) = phi[3];
  } else if (model == Model::kDiagonal) {
    m(0, 0) = phi[3];
    m(1, 1) = phi[4];
    m(2, 2) = phi[5];
  } else {
    m(0, 0) = phi[3];
    m(0, 1) = m(1, 0) = phi[4];
    m(0, 2) = m(2, 0) = phi[5];
    m(1, 1) = phi[6];
    m(1, 2) = m(2, 1) = phi[7];
    m(2, 2) = phi[8];
  }
  return m;
}

// Projects an ellipsoid on a model's parameters: the sphere takes r = det(M)^(1/3), the
// diagonal the diagonal of M.
Eigen::VectorXd to_parameters(Model model, const Ellipsoid& ellipsoid);
Ellipsoid from_parameters(Model model, const double* parameters);

// theta <-> (b, M).
Vector6d upper_triangle(const Eigen::Matrix3d& symmetric);
Eigen::Matrix3d symmetric_from_upper(const Eigen::Ref<const Vector6d>& upper);
Vector9d theta_from(const Eigen::Vector3d& offset, const Eigen::Matrix3d& shape);

// Which theta entries a model leaves free: the 9 x k basis E = d theta / d phi, so that
// theta = theta0 + E phi to first order:
//   kSphere    k = 4: b, and M scaled as a whole (at M = r I: phi_4 = delta r).
//   kDiagonal  k = 6: b, M_xx, M_yy, M_zz.
//   kSymmetric k = 9: the identity.
// Precondition: model != kAuto (resolve the model first).
Eigen::MatrixXd model_basis(Model model, const Eigen::Matrix3d& shape);

// Row d(signed distance)/d(phi) of a model at a closest point (envelope theorem): the
// closest point moves along the surface to first order, orthogonal to the normal.
void distance_jacobian(Model model, const ClosestPoint& point, double* row);

// d(M u)/d(M_xx, M_xy, M_xz, M_yy, M_yz, M_zz): 3 x 6. The residual r = m - b - M u then
// has J_residual_offset = -I3 and J_residual_shape = -shape_jacobian(u).
Eigen::Matrix<double, 3, 6> shape_jacobian(const Eigen::Vector3d& direction);

// The shape M = F W^-1 of a calibration (raw units): Calibration::ellipsoid_shape(),
// which writes it.
inline Eigen::Matrix3d shape_of(const Calibration& calibration) {
  return calibration.ellipsoid_shape();
}
// The ellipsoid { b + M u } of a calibration.
Ellipsoid ellipsoid_of(const Calibration& calibration);
// The calibration with offset b and W = F M^-1, F = field_strength when field_given,
// else F = det(M)^(1/3) (W normalised to det(W) = 1, F the fitted radius). Units are
// left empty.
Calibration calibration_from(const Eigen::Vector3d& offset, const Eigen::Matrix3d& shape,
                             bool field_given, double field_strength);

}  // namespace magcal::internal

#endif  // MAGCAL_SRC_ELLIPSOID_H_
