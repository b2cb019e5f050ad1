// The joint fit's covariance (gravity_fit.h, docs/gravity.md "Cramér–Rao bound" and
// "Structure"): the inverse of its Gauss-Newton information in gravity_fit.h's 13
// parameters, and the time-block sandwich's share of its residuals' correlation in time.
// Internal to gravity_fit.cc and its tests.
#ifndef MAGCAL_SRC_GRAVITY_COVARIANCE_H_
#define MAGCAL_SRC_GRAVITY_COVARIANCE_H_

#include <Eigen/Core>

#include "gravity_fit_cost.h"

namespace magcal::internal {

// The parameter count: b (3), W's upper triangle (6), the rotation vector (3), the dip.
inline constexpr int kGravityParameters = 13;

// The covariance at p, in gravity_fit.h's order, from the (loss-corrected) J^T J of the
// rows the solver used, mapped to the quaternion's tangent (Ceres' tangent is half the
// rotation vector), inverted after scaling to a unit diagonal; the dip's row and column
// zero when it is fixed. False when the information is singular (reciprocal condition
// below 1e-14, Ceres' default) or not finite.
bool joint_covariance(const GravityCostInput& input, const Parameters& p, bool dip_free,
                      Eigen::MatrixXd* covariance);

// The time-block sandwich C G C over `time_blocks` blocks (G the outer products of the
// blocks' scores), its size against the white-noise covariance C as a z statistic, and
// the covariance with its share ramped in from z = 1 to `significance`
// (residual_structure.h's ramp()). Without enough blocks, structured = C and z = 0.
struct TimeStructure {
  Eigen::MatrixXd structured;
  double z = 0.0;
};
TimeStructure joint_time_structure(const GravityCostInput& input, const Parameters& p,
                                   int time_blocks, double significance,
                                   const Eigen::MatrixXd& covariance);

}  // namespace magcal::internal

#endif  // MAGCAL_SRC_GRAVITY_COVARIANCE_H_
