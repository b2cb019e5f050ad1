#include "uncertainty.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <algorithm>
#include <cassert>
#include <cmath>

#include "gram_sum.h"

namespace magcal::internal {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDegreesPerRadian = 180.0 / kPi;

// The fixed direction set shared by the sphere averages, built once.
const Eigen::Matrix3Xd& sphere_average_directions() {
  static const Eigen::Matrix3Xd directions = fibonacci_sphere(kSphereAverageDirections);
  return directions;
}

// Symmetric basis matrix of upper-triangle entry k (xx, xy, xz, yy, yz, zz).
Eigen::Matrix3d symmetric_unit(int k) {
  Vector6d upper = Vector6d::Zero();
  upper(k) = 1.0;
  return symmetric_from_upper(upper);
}

template <typename WeightOf>
Matrix9d accumulate_information(const Eigen::Matrix3d& shape,
                                const Eigen::Ref<const Eigen::Matrix3Xd>& directions,
                                WeightOf weight_of) {
  const Eigen::Matrix3d shape_inverse = shape.inverse();
  GramSum<9, 64> information;  // 64 rows per rank update
  for (Eigen::Index i = 0; i < directions.cols(); ++i) {
    const double weight = weight_of(i);
    if (!(weight > 0.0)) continue;
    Eigen::Vector3d u = directions.col(i);
    const double norm = u.norm();
    if (!(norm > 0.0) || !std::isfinite(norm)) continue;
    u /= norm;
    // Schur-eliminate the direction: J_u = -M T spans the ellipsoid's tangent plane at
    // b + M u, so I - J_u (J_u^T J_u)^-1 J_u^T = n n^T with n the unit normal, which is
    // along M^-1 u. Only the residual's normal component informs theta.
    const Eigen::Vector3d normal = (shape_inverse * u).normalized();
    Vector9d column;
    column.head<3>() = normal;
    column.tail<6>() = shape_jacobian(u).transpose() * normal;
    information.add(std::sqrt(weight) * column);
  }
  return information.gram();
}

}  // namespace

Eigen::Matrix3Xd fibonacci_sphere(int count) {
  assert(count >= 1);
  Eigen::Matrix3Xd points(3, count);
  const double golden_angle = kPi * (3.0 - std::sqrt(5.0));
  for (int i = 0; i < count; ++i) {
    // z at the centres of `count` equal-area bands; longitude advances by the golden
    // angle.
    const double z = 1.0 - (2.0 * i + 1.0) / count;
    const double rho = std::sqrt(std::max(0.0, 1.0 - z * z));
    const double longitude = golden_angle * i;
    points.col(i) << rho * std::cos(longitude), rho * std::sin(longitude), z;
  }
  return points;
}

Matrix9d information_matrix(const Eigen::Vector3d& /*offset*/,
                            const Eigen::Matrix3d& shape,
                            const Eigen::Ref<const Eigen::Matrix3Xd>& directions) {
  return accumulate_information(shape, directions, [](Eigen::Index) { return 1.0; });
}

Matrix9d information_matrix(const Eigen::Vector3d& /*offset*/,
                            const Eigen::Matrix3d& shape,
                            const Eigen::Ref<const Eigen::Matrix3Xd>& directions,
                            const Eigen::Ref<const Eigen::VectorXd>& weights) {
  assert(weights.size() == directions.cols());
  return accumulate_information(shape, directions,
                                [&weights](Eigen::Index i) { return weights(i); });
}

bool theta_covariance(const Matrix9d& information, const Eigen::MatrixXd& basis,
                      double sigma, double min_reciprocal_condition, Matrix9d* covariance,
                      double* reciprocal_condition) {
  assert(basis.rows() == 9 && basis.cols() >= 1);
  double condition = 0.0;
  const auto finish = [&](bool ok) {
    if (reciprocal_condition != nullptr) *reciprocal_condition = condition;
    return ok;
  };
  if (!information.allFinite() || !basis.allFinite() || !std::isfinite(sigma)) {
    return finish(false);
  }
  const Eigen::MatrixXd reduced = basis.transpose() * information * basis;
  const Eigen::VectorXd diagonal = reduced.diagonal();
  if (!(diagonal.minCoeff() > 0.0)) return finish(false);
  // Jacobi scaling: every free parameter to unit information, so the condition number
  // compares correlations, not units (offset in uT vs. shape in uT per unit direction).
  const Eigen::VectorXd scale = diagonal.cwiseSqrt().cwiseInverse();
  const Eigen::MatrixXd scaled = scale.asDiagonal() * reduced * scale.asDiagonal();
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(scaled);
  if (eigen.info() != Eigen::Success) return finish(false);
  const Eigen::VectorXd values = eigen.eigenvalues();
  condition = values.maxCoeff() > 0.0
                  ? std::max(0.0, values.minCoeff()) / values.maxCoeff()
                  : 0.0;
  if (!(condition >= min_reciprocal_condition) || !(condition > 0.0))
    return finish(false);
  const Eigen::MatrixXd scaled_inverse = eigen.eigenvectors() *
                                         values.cwiseInverse().asDiagonal() *
                                         eigen.eigenvectors().transpose();
  const Eigen::MatrixXd reduced_basis = basis * scale.asDiagonal();
  Matrix9d result =
      sigma * sigma * reduced_basis * scaled_inverse * reduced_basis.transpose();
  *covariance = 0.5 * (result + result.transpose());
  return finish(true);
}

Vector9d direction_sensitivity(const Eigen::Matrix3d& shape_inverse,
                               const Eigen::Vector3d& u, const Eigen::Vector3d& k) {
  // For field direction u: delta h = -M^-1 (delta b + delta M u), and the angle is the
  // part of delta h perpendicular to u (docs/bound.md).
  const Eigen::Vector3d w = shape_inverse * k;
  Vector9d v;
  v.head<3>() = w;
  v.tail<6>() = shape_jacobian(u).transpose() * w;
  return v;
}

void add_direction_error_rows(const Eigen::Matrix3d& shape_inverse,
                              const Eigen::Vector3d& u, double scale,
                              GramSum<9, kDirectionRowChunk>* sum) {
  Eigen::Index axis = 0;
  u.cwiseAbs().minCoeff(&axis);
  const Eigen::Vector3d a = u.cross(Eigen::Vector3d::Unit(axis)).normalized();
  const Eigen::Vector3d b = u.cross(a);
  sum->add(scale * direction_sensitivity(shape_inverse, u, a));
  sum->add(scale * direction_sensitivity(shape_inverse, u, b));
}

Matrix9d direction_error_quadratic_form(const Eigen::Matrix3d& shape) {
  const Eigen::Matrix3d shape_inverse = shape.inverse();
  const Eigen::Matrix3Xd& directions = sphere_average_directions();
  GramSum<9, kDirectionRowChunk> sum;
  for (Eigen::Index i = 0; i < directions.cols(); ++i) {
    add_direction_error_rows(shape_inverse, directions.col(i), 1.0, &sum);
  }
  return sum.gram() / static_cast<double>(directions.cols());
}

double predicted_direction_error_deg(const Eigen::Vector3d& /*offset*/,
                                     const Eigen::Matrix3d& shape,
                                     const Matrix9d& theta_covariance) {
  const double mean_square =
      (direction_error_quadratic_form(shape) * theta_covariance).trace();
  return kDegreesPerRadian * std::sqrt(std::max(0.0, mean_square));
}

double direction_error_deg(const Calibration& truth, const Calibration& estimate) {
  const Eigen::Matrix3d truth_shape = truth.ellipsoid_shape();
  const Eigen::Matrix3Xd& directions = sphere_average_directions();
  double sum_squares = 0.0;
  for (Eigen::Index i = 0; i < directions.cols(); ++i) {
    const Eigen::Vector3d u = directions.col(i);
    const Eigen::Vector3d raw = truth.offset + truth_shape * u;
    const Eigen::Vector3d estimated = estimate.apply(raw);
    const double angle = std::atan2(u.cross(estimated).norm(), u.dot(estimated));
    sum_squares += angle * angle;
  }
  return kDegreesPerRadian *
         std::sqrt(sum_squares / static_cast<double>(directions.cols()));
}

Matrix9d calibration_jacobian(const Eigen::Matrix3d& shape, bool field_given,
                              double field_strength) {
  const Eigen::Matrix3d shape_inverse = shape.inverse();
  const double field = field_given ? field_strength : std::cbrt(shape.determinant());
  Matrix9d jacobian = Matrix9d::Zero();
  jacobian.topLeftCorner<3, 3>().setIdentity();
  for (int k = 0; k < 6; ++k) {
    const Eigen::Matrix3d unit = symmetric_unit(k);
    // d(M^-1) = -M^-1 dM M^-1; with F = det(M)^(1/3), dF = F/3 trace(M^-1 dM).
    Eigen::Matrix3d derivative = -field * shape_inverse * unit * shape_inverse;
    if (!field_given) {
      derivative += field / 3.0 * (shape_inverse * unit).trace() * shape_inverse;
    }
    jacobian.block<6, 1>(3, 3 + k) = upper_triangle(derivative);
  }
  return jacobian;
}

Matrix9d calibration_covariance(const Eigen::Matrix3d& shape,
                                const Matrix9d& theta_covariance, bool field_given,
                                double field_strength) {
  const Matrix9d jacobian = calibration_jacobian(shape, field_given, field_strength);
  const Matrix9d covariance = jacobian * theta_covariance * jacobian.transpose();
  return 0.5 * (covariance + covariance.transpose());
}

}  // namespace magcal::internal
