// The joint fit's residuals with analytic Jacobians, evaluated a chunk of samples per
// Ceres residual block (as refine.cc's projection form): the same residuals as
// gravity_residuals.h's autodiff functors (which tests/gravity_fit_cost_test.cc checks
// them against), without one block per sample. Internal to gravity_fit.cc and its tests.
#ifndef MAGCAL_SRC_GRAVITY_FIT_COST_H_
#define MAGCAL_SRC_GRAVITY_FIT_COST_H_

#include <ceres/ceres.h>

#include <Eigen/Core>
#include <vector>

#include "gravity_residuals.h"

namespace magcal::internal {

// The ambient parameter count Ceres sees: b (3), W's upper triangle (6), the unit
// quaternion (4), the dip (1).
constexpr int kAmbientParameters = 14;
using AmbientRow = Eigen::Matrix<double, kAmbientParameters, 1>;
using AmbientMatrix = Eigen::Matrix<double, kAmbientParameters, kAmbientParameters>;

// What the residuals read, fixed for a solve (pointers into gravity_fit.cc's data).
struct GravityCostInput {
  const Eigen::Ref<const Eigen::Matrix3Xd>* raw = nullptr;
  const Eigen::Ref<const Eigen::VectorXd>* weights = nullptr;
  const std::vector<Eigen::Index>* static_index = nullptr;  // sorted
  const Eigen::Matrix3Xd* down = nullptr;                   // per static sample
  const std::vector<double>* accel_norm = nullptr;          // per static sample
  const Eigen::VectorXd* magnitude_target = nullptr;        // 1 + c_i, every sample
  const Eigen::VectorXd* dip_target = nullptr;              // 1 + V_k, per static sample
  double sigma_m = 0.0;
  double sigma_a = 0.0;
  const ceres::LossFunction* loss = nullptr;  // nullptr: plain least squares
};

// The parameters as the rows use them, computed once per evaluation.
struct RowParameters {
  explicit RowParameters(const Parameters& p);
  Eigen::Vector3d offset;
  Eigen::Matrix3d soft_iron, alignment;
  double sin_dip, cos_dip;
  Eigen::Matrix<double, 4, 3> plus_jacobian;  // of the quaternion manifold at R
};

// MagnitudeResidual's value and its gradient in the ambient parameters (the quaternion
// and dip entries zero).
double magnitude_row(const Eigen::Vector3d& raw, double target, double sigma_m,
                     double weight_root, const RowParameters& p, AmbientRow* gradient);
// DipResidual's value and its gradient. The quaternion's entries are the tangent
// gradient mapped back by the manifold's Plus Jacobian (orthonormal columns at a unit
// quaternion), so that J * PlusJacobian is the tangent Jacobian; the radial entry is 0.
double dip_row(const Eigen::Vector3d& raw, const Eigen::Vector3d& down, double sigma_m,
               double sigma_down, double weight_root, double dip_target,
               const RowParameters& p, AmbientRow* gradient);

// The gradient of a . E c over W's upper triangle, E the symmetric basis matrix of each
// entry (gravity_residuals.h's order xx, xy, xz, yy, yz, zz).
Vector6d symmetric_gradient(const Eigen::Vector3d& a, const Eigen::Vector3d& c);

// Sum over the samples [begin, end) and the static samples among them of the (loss-
// corrected, as Ceres' Corrector) J^T J, J^T r and cost terms rho(r^2) (r^2 without a
// loss). jtj may be null for J^T r and the cost, both for the cost alone. False on a
// non-finite value.
bool accumulate_normal_equations(const GravityCostInput& input, Eigen::Index begin,
                                 Eigen::Index end, const Parameters& p,
                                 AmbientMatrix* jtj, AmbientRow* jtr, double* cost);

// sum_b g_b g_b^T over `blocks` consecutive time blocks of equal length (samples in
// order), g_b = J_b^T r_b the (loss-corrected) score of block b in the ambient
// parameters: the middle of the time-block sandwich (docs/gravity.md, "Structure").
// False on a non-finite value.
bool block_score_outer(const GravityCostInput& input, const Parameters& p, int blocks,
                       AmbientMatrix* outer);

// Ceres' Plus Jacobian of the quaternion manifold at q (4 x 3).
Eigen::Matrix<double, 4, 3> quaternion_plus_jacobian(const double* q);

// Adds the cost of every sample to problem, kChunk samples per residual block on the
// blocks (offset, upper, rotation, dip) of p. The input must outlive the problem.
void add_chunked_residuals(const GravityCostInput& input, Parameters* p,
                           ceres::Problem* problem);

}  // namespace magcal::internal

#endif  // MAGCAL_SRC_GRAVITY_FIT_COST_H_
