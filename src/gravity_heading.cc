// The static samples' headings (gravity_heading.h).
#include "gravity_heading.h"

#include <algorithm>
#include <cmath>

#include "gravity_covariance.h"
#include "gravity_fit_cost.h"

namespace magcal::internal {
namespace {

constexpr double kDegToRad = 3.14159265358979323846 / 180.0;

// The horizontal axes (e1, e2) of the heading about down.
void heading_axes(const Eigen::Vector3d& down, Eigen::Vector3d* e1, Eigen::Vector3d* e2) {
  Eigen::Vector3d reference = Eigen::Vector3d::UnitX();
  if (std::abs(down.x()) > 0.9) reference = Eigen::Vector3d::UnitY();
  *e1 = (reference - reference.dot(down) * down).normalized();
  *e2 = down.cross(*e1);
}

double body_heading(const Eigen::Vector3d& h, const Eigen::Vector3d& down) {
  Eigen::Vector3d e1, e2;
  heading_axes(down, &e1, &e2);
  return std::atan2(h.dot(e2), h.dot(e1));
}

}  // namespace

Eigen::VectorXd static_headings(const StaticView& data, const Parameters& p) {
  const Eigen::Matrix3d a = p.alignment() * p.soft_iron();
  Eigen::VectorXd headings(static_cast<Eigen::Index>(data.static_index.size()));
  for (Eigen::Index k = 0; k < headings.size(); ++k) {
    headings(k) = body_heading(a * (data.raw.col(data.static_index[k]) - p.offset),
                               data.down.col(k));
  }
  return headings;
}

// sqrt(mean_i J_i Sigma J_i^T) over the static samples, J_i = d heading_i / d theta:
// with heading = atan2(h . e2, h . e1), h = R W (m - b), d heading / dh = (x e2 - y e1)
// / (x^2 + y^2), x = h . e1, y = h . e2; then dh = -R W db, R dW (m - b), r x h (the
// rotation vector), and 0 for the dip.
Eigen::MatrixXd heading_jacobian(const StaticView& data, const Parameters& p) {
  const auto n = static_cast<Eigen::Index>(data.static_index.size());
  const Eigen::Matrix3d r = p.alignment();
  const Eigen::Matrix3d a = r * p.soft_iron();
  Eigen::MatrixXd jacobian = Eigen::MatrixXd::Zero(n, kGravityParameters);
  for (Eigen::Index k = 0; k < n; ++k) {
    Eigen::Vector3d e1, e2;
    heading_axes(data.down.col(k), &e1, &e2);
    const Eigen::Vector3d v = data.raw.col(data.static_index[k]) - p.offset;
    const Eigen::Vector3d h = a * v;
    const double x = h.dot(e1);
    const double y = h.dot(e2);
    const Eigen::Vector3d g = (x * e2 - y * e1) / (x * x + y * y);
    jacobian.row(k).segment<3>(0) = -(a.transpose() * g).transpose();
    jacobian.row(k).segment<6>(3) = symmetric_gradient(r.transpose() * g, v).transpose();
    jacobian.row(k).segment<3>(9) = h.cross(g).transpose();
  }
  return jacobian;
}

double predicted_heading_deg(const Eigen::MatrixXd& jacobian,
                             const Eigen::MatrixXd& covariance) {
  if (jacobian.rows() == 0) return 0.0;
  const double mean_variance = (jacobian * covariance).cwiseProduct(jacobian).sum() /
                               static_cast<double>(jacobian.rows());
  return std::sqrt(std::max(0.0, mean_variance)) / kDegToRad;
}

double heading_spread(const Eigen::VectorXd& headings) {
  if (headings.size() == 0) return 0.0;
  const double c = headings.array().cos().mean();
  const double s = headings.array().sin().mean();
  return 1.0 - std::hypot(c, s);
}

}  // namespace magcal::internal
