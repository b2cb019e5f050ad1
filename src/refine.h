// Maximum-likelihood geometric refinement of an ellipsoid fit, in raw space.
//
// Model (see ellipsoid.h): m_i = b + M u_i + noise, |u_i| = 1, noise isotropic Gaussian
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
//    the 4, 6 or 9 model parameters (their layout: ellipsoid.h). The production path.
//  - refine_latent(): the reference form. A latent unit direction per sample on
//    ceres::SphereManifold<3>, residual m_i - (b + M u_i), autodiff, DENSE_SCHUR. Slow
//    (the Schur elimination dominates); for tests.
#ifndef MAGCAL_SRC_REFINE_H_
#define MAGCAL_SRC_REFINE_H_

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "ellipsoid.h"
#include "magcal/fit.h"

namespace magcal::internal {

struct RefineOptions {
  Model model = Model::kSymmetric;  // kSphere, kDiagonal or kSymmetric
  Loss loss = Loss::kNone;
  double loss_scale = 1.0;  // raw units; used when loss != kNone, must be > 0
  int max_iterations = 100;
  int num_threads = 1;   // threads evaluating the residuals (FitOptions::num_threads)
  bool verbose = false;  // full Ceres report instead of the brief one
  // Relative cost change at which Ceres stops. 1e-10 leaves the estimate about
  // sqrt(1e-10 N) standard deviations from the optimum (0.01 at N = 10^6; refine.cc).
  double function_tolerance = 1e-10;
  // A weight per sample (size N, each >= 0 and finite; 0 leaves the sample out), or
  // null for 1 each: the objective is sum_i w_i rho(d_i^2) (FitOptions::weighting).
  const Eigen::VectorXd* weights = nullptr;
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

}  // namespace magcal::internal

#endif  // MAGCAL_SRC_REFINE_H_
