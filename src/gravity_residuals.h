// The joint fit's residuals (gravity_fit.h states the model and the noise): small
// functors templated on the scalar, for Ceres' automatic differentiation, and the
// parameter blocks they read. The fit evaluates them with analytic Jacobians a chunk at
// a time (gravity_fit_cost.h); these functors are their statement, against which
// tests/gravity_fit_cost_test.cc checks the rows. Internal to gravity_fit.cc and its
// tests.
#ifndef MAGCAL_SRC_GRAVITY_RESIDUALS_H_
#define MAGCAL_SRC_GRAVITY_RESIDUALS_H_

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <Eigen/Core>
#include <cmath>

#include "ellipsoid.h"

namespace magcal::internal {

template <typename T>
Eigen::Matrix<T, 3, 3> symmetric_matrix(const T* upper) {
  Eigen::Matrix<T, 3, 3> w;
  w << upper[0], upper[1], upper[2], upper[1], upper[3], upper[4], upper[2], upper[4],
      upper[5];
  return w;
}

// (|W (m - b)| - (1 + c_i)) / sigma_i(theta) times sqrt(w_i), sigma_i(theta) =
// sigma_m |W h^|: the first-order orthogonal distance (a Sampson distance), so that the
// fit gains nothing by shapes that shrink the noise's effect; c_i is the noise's bias
// of |h| (gravity_fit.h).
struct MagnitudeResidual {
  MagnitudeResidual(const Eigen::Vector3d& raw, double target, double sigma_m,
                    double weight_root)
      : raw(raw), target(target), sigma_m(sigma_m), weight_root(weight_root) {}

  template <typename T>
  bool operator()(const T* offset, const T* upper, T* residual) const {
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> b(offset);
    const Eigen::Matrix<T, 3, 3> w = symmetric_matrix(upper);
    const Eigen::Matrix<T, 3, 1> h = w * (raw.cast<T>() - b);
    const T norm = h.norm();
    const T sigma = T(sigma_m) * (w * h).norm() / norm;
    residual[0] = T(weight_root) * (norm - T(target)) / sigma;
    return true;
  }

  static ceres::CostFunction* Create(const Eigen::Vector3d& raw, double target,
                                     double sigma_m, double weight_root) {
    return new ceres::AutoDiffCostFunction<MagnitudeResidual, 1, 3, 6>(
        new MagnitudeResidual(raw, target, sigma_m, weight_root));
  }

  Eigen::Vector3d raw;
  double target, sigma_m, weight_root;
};

// (h^ . down - (1 + V_i) sin(dip)) / sigma_d,i(theta) times sqrt(w_i), h = R W (m - b),
// R from the unit quaternion (w, x, y, z), sigma_d,i(theta) and V_i (dip_target = 1 +
// V_i) as in gravity_fit.h: a Sampson distance. With sigma_d,i held fixed the fit would
// shrink the horizontal field, which shrinks the noise's share of the dip residual: a
// pull towards the degenerate solution that biased the dip by 0.2-0.9 deg on level-only
// data (docs/gravity.md).
struct DipResidual {
  DipResidual(const Eigen::Vector3d& raw, const Eigen::Vector3d& down, double sigma_m,
              double sigma_down, double weight_root, double dip_target)
      : raw(raw),
        down(down),
        sigma_m(sigma_m),
        sigma_down(sigma_down),
        weight_root(weight_root),
        dip_target(dip_target) {}

  template <typename T>
  bool operator()(const T* offset, const T* upper, const T* rotation, const T* dip,
                  T* residual) const {
    using std::sin;
    using std::sqrt;
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> b(offset);
    const Eigen::Matrix<T, 3, 3> w = symmetric_matrix(upper);
    const Eigen::Matrix<T, 3, 1> h_mag = w * (raw.cast<T>() - b);
    const T norm = h_mag.norm();
    const Eigen::Matrix<T, 3, 1> unit_mag = h_mag / norm;
    // down in the magnetometer's frame: R^T down.
    const T inverse[4] = {rotation[0], -rotation[1], -rotation[2], -rotation[3]};
    const Eigen::Matrix<T, 3, 1> down_accel = down.cast<T>();
    Eigen::Matrix<T, 3, 1> down_mag;
    ceres::UnitQuaternionRotatePoint(inverse, down_accel.data(), down_mag.data());
    const T cosine = unit_mag.dot(down_mag);
    const Eigen::Matrix<T, 3, 1> across = down_mag - cosine * unit_mag;  // P_h down
    const T var_mag = T(sigma_m * sigma_m) * (w * across).squaredNorm() / (norm * norm);
    const T var_down = T(sigma_down * sigma_down) * (T(1.0) - cosine * cosine);
    residual[0] = T(weight_root) * (cosine - T(dip_target) * sin(dip[0])) /
                  sqrt(var_mag + var_down);
    return true;
  }

  static ceres::CostFunction* Create(const Eigen::Vector3d& raw,
                                     const Eigen::Vector3d& down, double sigma_m,
                                     double sigma_down, double weight_root,
                                     double dip_target) {
    return new ceres::AutoDiffCostFunction<DipResidual, 1, 3, 6, 4, 1>(
        new DipResidual(raw, down, sigma_m, sigma_down, weight_root, dip_target));
  }

  Eigen::Vector3d raw;
  Eigen::Vector3d down;
  double sigma_m, sigma_down, weight_root;
  double dip_target;  // 1 + V_k (gravity_fit.h): the Sampson weighting's second order
};

// The estimate, in the blocks Ceres sees.
struct Parameters {
  Eigen::Vector3d offset;
  Vector6d upper;                             // W's upper triangle
  double rotation[4] = {1.0, 0.0, 0.0, 0.0};  // unit quaternion (w, x, y, z)
  double dip = 0.0;

  Eigen::Matrix3d soft_iron() const { return symmetric_matrix(upper.data()); }
  Eigen::Matrix3d alignment() const {
    Eigen::Matrix3d r;
    ceres::QuaternionToRotation(rotation, ceres::ColumnMajorAdapter3x3(r.data()));
    return r;
  }
};

}  // namespace magcal::internal

#endif  // MAGCAL_SRC_GRAVITY_RESIDUALS_H_
