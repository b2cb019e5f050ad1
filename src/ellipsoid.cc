// The ellipsoid, its parameters and its calibration. The projection's maths is in
// docs/likelihood.md.
#include "ellipsoid.h"

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>
#include <system_error>
#include <thread>

namespace magcal::internal {
namespace {

// Newton on the Lagrange multiplier converges quadratically from its safe side; 60 steps
// is far more than the ~5 it takes, and bounds the work on pathological input.
constexpr int kMaxNewtonSteps = 60;
// Samples from which project_all() splits the work: a thread costs tens of microseconds,
// 50000 projections a few milliseconds.
constexpr Eigen::Index kParallelProjection = 50000;
}  // namespace

EllipsoidProjector::EllipsoidProjector(const Ellipsoid& ellipsoid)
    : centre_(ellipsoid.centre) {
  if (!ellipsoid.centre.allFinite() || !ellipsoid.shape.allFinite()) return;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(ellipsoid.shape);
  if (eigen.info() != Eigen::Success) return;
  axes_ = eigen.eigenvectors();
  semi_axes_ = eigen.eigenvalues();
  valid_ = semi_axes_.minCoeff() > 0.0 &&
           semi_axes_.minCoeff() > 1e-12 * semi_axes_.maxCoeff();
}

ClosestPoint EllipsoidProjector::project(const Eigen::Vector3d& raw,
                                         double* multiplier) const {
  // Principal coordinates y; the closest point z_k = a_k^2 y_k / (a_k^2 + t) where t
  // solves f(t) = sum (a_k y_k / (a_k^2 + t))^2 - 1 = 0 on t > -min a_k^2. f is convex
  // and decreasing there. Samples lie near the surface, so t = 0 is close to the root:
  // Newton from there, kept inside a bracket [lo, hi] with f(lo) >= 0 >= f(hi), and
  // bisection whenever a step would leave it. lo starts at max_k (a_k |y_k| - a_k^2),
  // where f >= 0 because that term alone is >= 1.
  const Eigen::Vector3d y = axes_.transpose() * (raw - centre_);
  const double a2[3] = {semi_axes_(0) * semi_axes_(0), semi_axes_(1) * semi_axes_(1),
                        semi_axes_(2) * semi_axes_(2)};
  const double p[3] = {semi_axes_(0) * y(0), semi_axes_(1) * y(1), semi_axes_(2) * y(2)};
  const double a2_min = std::min({a2[0], a2[1], a2[2]});
  const double a2_max = std::max({a2[0], a2[1], a2[2]});
  double lo = -a2_min;
  for (int k = 0; k < 3; ++k) lo = std::max(lo, std::abs(p[k]) - a2[k]);
  double hi = std::numeric_limits<double>::infinity();
  double t = std::max(0.0, lo);
  if (multiplier != nullptr && std::isfinite(*multiplier) && *multiplier > lo) {
    t = *multiplier;
  }
  for (int step = 0; step < kMaxNewtonSteps; ++step) {
    double f = -1.0, slope = 0.0;
    for (int k = 0; k < 3; ++k) {
      const double inverse = 1.0 / (a2[k] + t);
      const double q = p[k] * inverse;
      f += q * q;
      slope -= 2.0 * q * q * inverse;
    }
    if (f > 0.0) {
      lo = t;
    } else if (f < 0.0) {
      hi = t;
    } else {
      break;
    }
    double next = slope < 0.0 ? t - f / slope : 0.5 * (lo + hi);
    if (!(next > lo && next < hi)) {
      next = std::isfinite(hi) ? 0.5 * (lo + hi) : 2.0 * std::abs(t) + a2_max;
    }
    const double change = std::abs(next - t);
    t = next;
    // Convergence is quadratic with error_next ~ error^2 / a^2, so a step below 1e-8 of
    // the scale leaves an error near 1e-16 of it: round-off.
    if (change <= 1e-8 * (std::abs(t) + a2_max)) break;
  }
  if (multiplier != nullptr) *multiplier = t;
  Eigen::Vector3d u_principal(p[0] / (a2[0] + t), p[1] / (a2[1] + t), p[2] / (a2[2] + t));
  const double u_norm = u_principal.norm();
  if (u_norm > 0.0 && std::isfinite(u_norm)) {
    u_principal /= u_norm;
  } else {
    // The sample is the centre (or its shortest-axis coordinate is zero deep inside):
    // the end of the shortest axis is a closest point.
    u_principal = Eigen::Vector3d::Zero();
    Eigen::Index shortest;
    semi_axes_.minCoeff(&shortest);
    u_principal(shortest) = 1.0;
  }
  // z_k / a_k = a_k y_k / (a_k^2 + t) = u_k. Snap onto the surface with the normalised
  // direction; the outward normal is the gradient of |z / a|^2, i.e. u / a.
  const Eigen::Vector3d on_surface = semi_axes_.cwiseProduct(u_principal);
  const Eigen::Vector3d n_principal = u_principal.cwiseQuotient(semi_axes_).normalized();
  ClosestPoint point;
  point.direction = axes_ * u_principal;
  point.normal = axes_ * n_principal;
  point.signed_distance = n_principal.dot(y - on_surface);
  return point;
}

Eigen::VectorXd to_parameters(Model model, const Ellipsoid& ellipsoid) {
  Eigen::VectorXd p(parameter_count(model));
  p.head<3>() = ellipsoid.centre;
  const Eigen::Matrix3d& m = ellipsoid.shape;
  if (model == Model::kSphere) {
    p(3) = std::cbrt(m.determinant());
  } else if (model == Model::kDiagonal) {
    p.tail<3>() = m.diagonal();
  } else {
    p.tail<6>() << m(0, 0), m(0, 1), m(0, 2), m(1, 1), m(1, 2), m(2, 2);
  }
  return p;
}

Ellipsoid from_parameters(Model model, const double* parameters) {
  Ellipsoid ellipsoid;
  ellipsoid.centre = Eigen::Map<const Eigen::Vector3d>(parameters);
  ellipsoid.shape = shape_from_parameters(model, parameters);
  return ellipsoid;
}

void distance_jacobian(Model model, const ClosestPoint& point, double* row) {
  // d = n . (m - b - M u*): dd/db = -n, dd/dM_jk = -n^T dM/dM_jk u*.
  const Eigen::Vector3d& n = point.normal;
  const Eigen::Vector3d& u = point.direction;
  row[0] = -n(0);
  row[1] = -n(1);
  row[2] = -n(2);
  if (model == Model::kSphere) {
    row[3] = -n.dot(u);
  } else if (model == Model::kDiagonal) {
    row[3] = -n(0) * u(0);
    row[4] = -n(1) * u(1);
    row[5] = -n(2) * u(2);
  } else {
    row[3] = -n(0) * u(0);
    row[4] = -(n(0) * u(1) + n(1) * u(0));
    row[5] = -(n(0) * u(2) + n(2) * u(0));
    row[6] = -n(1) * u(1);
    row[7] = -(n(1) * u(2) + n(2) * u(1));
    row[8] = -n(2) * u(2);
  }
}

bool project_all(const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
                 const Ellipsoid& ellipsoid, Eigen::VectorXd* distances,
                 Eigen::Matrix3Xd* directions, int threads) {
  const EllipsoidProjector projector(ellipsoid);
  if (!projector.valid()) return false;
  if (distances != nullptr) distances->resize(raw.cols());
  if (directions != nullptr) directions->resize(3, raw.cols());
  auto project_range = [&](Eigen::Index begin, Eigen::Index end) {
    for (Eigen::Index i = begin; i < end; ++i) {
      const ClosestPoint point = projector.project(raw.col(i));
      if (distances != nullptr) (*distances)(i) = point.signed_distance;
      if (directions != nullptr) directions->col(i) = point.direction;
    }
  };
  const Eigen::Index n = raw.cols();
  if (threads < 2 || n < kParallelProjection) {
    project_range(0, n);
    return true;
  }
  std::thread second;
  try {
    second = std::thread(project_range, n / 2, n);
  } catch (const std::system_error&) {
    project_range(0, n);  // no thread to be had: all on this one
    return true;
  }
  project_range(0, n / 2);
  second.join();
  return true;
}

Vector6d upper_triangle(const Eigen::Matrix3d& symmetric) {
  Vector6d upper;
  upper << symmetric(0, 0), symmetric(0, 1), symmetric(0, 2), symmetric(1, 1),
      symmetric(1, 2), symmetric(2, 2);
  return upper;
}

Eigen::Matrix3d symmetric_from_upper(const Eigen::Ref<const Vector6d>& upper) {
  Eigen::Matrix3d symmetric;
  symmetric << upper(0), upper(1), upper(2), upper(1), upper(3), upper(4), upper(2),
      upper(4), upper(5);
  return symmetric;
}

Vector9d theta_from(const Eigen::Vector3d& offset, const Eigen::Matrix3d& shape) {
  Vector9d theta;
  theta << offset, upper_triangle(shape);
  return theta;
}

Ellipsoid ellipsoid_of(const Calibration& calibration) {
  return Ellipsoid{calibration.offset, calibration.ellipsoid_shape()};
}

Calibration calibration_from(const Eigen::Vector3d& offset, const Eigen::Matrix3d& shape,
                             bool field_given, double field_strength) {
  Calibration calibration;
  calibration.offset = offset;
  const double field = field_given ? field_strength : std::cbrt(shape.determinant());
  const Eigen::Matrix3d soft_iron = field * shape.inverse();
  calibration.soft_iron = 0.5 * (soft_iron + soft_iron.transpose());
  calibration.field_strength = field;
  return calibration;
}

Eigen::Matrix<double, 3, 6> shape_jacobian(const Eigen::Vector3d& direction) {
  const double x = direction.x(), y = direction.y(), z = direction.z();
  Eigen::Matrix<double, 3, 6> jacobian;
  // Columns: M_xx, M_xy, M_xz, M_yy, M_yz, M_zz. An off-diagonal entry appears twice in
  // M, so it moves two rows of M u.
  jacobian << x, y, z, 0, 0, 0,  //
      0, x, 0, y, z, 0,          //
      0, 0, x, 0, y, z;
  return jacobian;
}

Eigen::MatrixXd model_basis(Model model, const Eigen::Matrix3d& shape) {
  assert(model != Model::kAuto);
  switch (model) {
    case Model::kSphere: {
      Eigen::MatrixXd basis = Eigen::MatrixXd::Zero(9, 4);
      basis.topLeftCorner<3, 3>().setIdentity();
      // M scaled as a whole, normalised so that at M = r I the parameter is delta r.
      const double mean_axis = shape.trace() / 3.0;
      basis.block<6, 1>(3, 3) =
          mean_axis > 0.0 ? Vector6d(upper_triangle(shape) / mean_axis)
                          : Vector6d(upper_triangle(Eigen::Matrix3d::Identity()));
      return basis;
    }
    case Model::kDiagonal: {
      Eigen::MatrixXd basis = Eigen::MatrixXd::Zero(9, 6);
      basis.topLeftCorner<3, 3>().setIdentity();
      basis(3, 3) = 1.0;  // M_xx
      basis(6, 4) = 1.0;  // M_yy
      basis(8, 5) = 1.0;  // M_zz
      return basis;
    }
    case Model::kSymmetric:
    case Model::kAuto:
      break;
  }
  return Eigen::MatrixXd::Identity(9, 9);
}

}  // namespace magcal::internal
