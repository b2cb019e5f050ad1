// The joint fit's covariance and its time-block share (gravity_covariance.h).
#include "gravity_covariance.h"

#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <algorithm>
#include <cmath>

#include "residual_structure.h"

namespace magcal::internal {
namespace {

// The map from gravity_fit.h's 13 parameters to Ceres' 14 ambient ones at p: Ceres'
// quaternion tangent is half the rotation vector (Plus = [cos|d|, sin|d| d^] * q).
Eigen::Matrix<double, kAmbientParameters, kGravityParameters> tangent_map(
    const Parameters& p) {
  Eigen::Matrix<double, kAmbientParameters, kGravityParameters> tangent;
  tangent.setZero();
  tangent.topLeftCorner<9, 9>().setIdentity();
  tangent.block<4, 3>(9, 9) = 0.5 * quaternion_plus_jacobian(p.rotation);
  tangent(13, 12) = 1.0;
  return tangent;
}

}  // namespace

bool joint_covariance(const GravityCostInput& input, const Parameters& p, bool dip_free,
                      Eigen::MatrixXd* covariance) {
  AmbientMatrix jtj;
  AmbientRow jtr;
  double cost = 0.0;
  if (!accumulate_normal_equations(input, 0, input.raw->cols(), p, &jtj, &jtr, &cost))
    return false;
  const auto tangent = tangent_map(p);
  const int size = dip_free ? kGravityParameters : kGravityParameters - 1;
  const Eigen::MatrixXd information =
      (tangent.transpose() * jtj * tangent).topLeftCorner(size, size);
  // Scaled to a unit diagonal, so that the test does not depend on the raw units.
  const Eigen::VectorXd diagonal = information.diagonal();
  if (!(diagonal.minCoeff() > 0.0)) return false;
  const Eigen::VectorXd scale = diagonal.cwiseSqrt().cwiseInverse();
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(
      scale.asDiagonal() * information * scale.asDiagonal());
  const Eigen::VectorXd values = eigen.eigenvalues();
  if (!(values.minCoeff() > 1e-14 * values.maxCoeff())) return false;
  covariance->setZero(kGravityParameters, kGravityParameters);
  covariance->topLeftCorner(size, size) =
      scale.asDiagonal() * eigen.eigenvectors() * values.cwiseInverse().asDiagonal() *
      eigen.eigenvectors().transpose() * scale.asDiagonal();
  return covariance->allFinite();
}

TimeStructure joint_time_structure(const GravityCostInput& input, const Parameters& p,
                                   int time_blocks, double significance,
                                   const Eigen::MatrixXd& covariance) {
  TimeStructure out;
  out.structured = covariance;
  const int blocks = static_cast<int>(std::min<Eigen::Index>(
      time_blocks, std::max<Eigen::Index>(1, input.raw->cols() / 2)));
  AmbientMatrix outer;
  if (blocks <= kGravityParameters || !block_score_outer(input, p, blocks, &outer))
    return out;
  const auto tangent = tangent_map(p);
  const Eigen::MatrixXd& c = covariance;
  const Eigen::MatrixXd middle = tangent.transpose() * outer * tangent;
  const Eigen::MatrixXd sandwich = static_cast<double>(blocks) /
                                   static_cast<double>(blocks - kGravityParameters) * c *
                                   middle * c;
  // Sizes in the information metric: tr(C^+ S) against tr(C^+ C), the pseudo-inverse
  // leaving out a fixed dip's zero row.
  const Eigen::MatrixXd information = c.completeOrthogonalDecomposition().pseudoInverse();
  const double white_size = (information * c).trace();
  const double time_size = (information * sandwich).trace();
  if (!(white_size > 0.0) || !std::isfinite(time_size)) return out;
  out.z = (time_size / white_size - 1.0) /
          std::sqrt(2.0 / static_cast<double>(blocks - kGravityParameters));
  out.structured = c + ramp(out.z, significance) * (sandwich - c);
  return out;
}

}  // namespace magcal::internal
