// The heading of the joint fit's static samples about their down, in the body frame
// (gravity_fit.h): what the guard's heading spread and the predicted level-use heading
// error are computed from (docs/gravity.md, "Cramer-Rao bound of the joint model").
#ifndef MAGCAL_SRC_GRAVITY_HEADING_H_
#define MAGCAL_SRC_GRAVITY_HEADING_H_

#include <Eigen/Core>
#include <vector>

#include "gravity_residuals.h"

namespace magcal::internal {

// The static samples of a joint fit: columns static_index of raw (3 x N, raw units) and
// the unit down of each (3 x K, accelerometer frame).
struct StaticView {
  const Eigen::Ref<const Eigen::Matrix3Xd>& raw;
  const std::vector<Eigen::Index>& static_index;
  const Eigen::Matrix3Xd& down;
};

// The heading (rad) of h_k = R W (m_k - b) about down_k: the angle of h's horizontal part
// from the horizontal part of the body's x axis (y when down is along x).
Eigen::VectorXd static_headings(const StaticView& data, const Parameters& p);

// 1 - |mean of (cos, sin) heading|: 0 when every heading is the same, 1 when spread.
double heading_spread(const Eigen::VectorXd& headings);

// d heading_k / d theta of each static sample (K x 13, gravity_fit.h's order), and
// from it the predicted RMS heading error over the static samples' attitudes, degrees:
// sqrt(mean_k J_k Sigma J_k^T) for a covariance Sigma (13 x 13).
Eigen::MatrixXd heading_jacobian(const StaticView& data, const Parameters& p);
double predicted_heading_deg(const Eigen::MatrixXd& jacobian,
                             const Eigen::MatrixXd& covariance);

}  // namespace magcal::internal

#endif  // MAGCAL_SRC_GRAVITY_HEADING_H_
