// Maximum-likelihood geometric refinement of an ellipsoid fit, in raw space.
//
// Model (see uncertainty.h): m_i = b + M u_i + noise, |u_i| = 1, noise isotropic Gaussian
// with sigma per axis. The maximum-likelihood estimate minimises
//   sum_i rho( d_i(theta)^2 ),   d_i = signed orthogonal distance of m_i to the
//   ellipsoid,
// rho the robust loss (identity for Loss::kNone). docs/likelihood.md has the maths.
//
// Two solvers of the same objective:
//  - refine(): variable projection. Each residual is the signed distance of a sample to
//    the current ellipsoid, from a per-sample closest-point solve (1-D Newton on the
//    Lagrange multiplier in the principal axes). Its Jacobian follows from the envelope
//    theorem, J_i = -n_i^T d(b + M u*_i)/d(theta) at the closest point. Ceres sees only
//    the 4, 6 or 9 model parameters. The production path.
//  - refine_latent(): the reference form. A latent unit direction per sample on
//    ceres::SphereManifold<3>, residual m_i - (b + M u_i), autodiff, DENSE_SCHUR. Slow
//    (the Schur elimination dominates); for tests.
#ifndef MAGCAL_SRC_REFINE_H_
#define MAGCAL_SRC_REFINE_H_

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "magcal/fit.h"

namespace magcal::internal {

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
  ClosestPoint project(const Eigen::Vector3d& raw) const;

 private:
  Eigen::Vector3d centre_;
  Eigen::Matrix3d axes_;       // V, columns = principal axes
  Eigen::Vector3d semi_axes_;  // a, shape = V diag(a) V^T
  bool valid_ = false;
};

// Parameters of each model (kAuto is not a parameterisation):
//   sphere    (b_x, b_y, b_z, r)                     M = r I
//   diagonal  (b_x, b_y, b_z, M_xx, M_yy, M_zz)
//   symmetric (b_x, b_y, b_z, M_xx, M_xy, M_xz, M_yy, M_yz, M_zz)
int parameter_count(Model model);
// Projects an ellipsoid on a model: the sphere takes r = det(M)^(1/3), the diagonal the
// diagonal of M.
Eigen::VectorXd to_parameters(Model model, const Ellipsoid& ellipsoid);
Ellipsoid from_parameters(Model model, const double* parameters);

// Row d(signed distance)/d(parameters) at a closest point (envelope theorem): the
// closest point moves along the surface to first order, orthogonal to the normal.
void distance_jacobian(Model model, const ClosestPoint& point, double* row);

struct RefineOptions {
  Model model = Model::kSymmetric;  // kSphere, kDiagonal or kSymmetric
  Loss loss = Loss::kNone;
  double loss_scale = 1.0;  // raw units; used when loss != kNone, must be > 0
  int max_iterations = 100;
  int num_threads = 2;   // the machine has 2 cores
  bool verbose = false;  // full Ceres report instead of the brief one
  // Relative cost change at which Ceres stops. 1e-10 leaves the estimate about
  // sqrt(1e-10 N) standard deviations from the optimum (0.01 at N = 10^6; refine.cc).
  double function_tolerance = 1e-10;
  // Samples to leave out (non-zero entries), or null for none; size N when given.
  const std::vector<std::uint8_t>* excluded = nullptr;
};

struct RefineResult {
  bool success = false;  // converged (not just stopped at the cap), valid ellipsoid
  std::string message;   // why not, when !success
  Ellipsoid ellipsoid;
  int iterations = 0;
  std::string termination;  // Ceres' termination type, e.g. "CONVERGENCE"
  std::string report;       // Ceres' brief (or full) report
  double final_cost = 0.0;  // 0.5 sum rho(d_i^2)
};

RefineResult refine(const Eigen::Ref<const Eigen::Matrix3Xd>& raw, const Ellipsoid& start,
                    const RefineOptions& options);
RefineResult refine_latent(const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
                           const Ellipsoid& start, const RefineOptions& options);

// Signed distances (N) and closest-point directions u* (3 x N) of every sample; either
// output may be null. False when the ellipsoid is invalid.
bool project_all(const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
                 const Ellipsoid& ellipsoid, Eigen::VectorXd* distances,
                 Eigen::Matrix3Xd* directions);

}  // namespace magcal::internal

#endif  // MAGCAL_SRC_REFINE_H_
