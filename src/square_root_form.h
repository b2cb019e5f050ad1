// A chunk of least-squares rows as one Ceres residual block of p + 1 rows, p the
// parameter count (refine.cc, gravity_fit_cost.cc, gyro_fit_cost.cc). Gauss-Newton and
// Levenberg-Marquardt see a problem only through J^T J, J^T r and r^T r; with
// J^T J = V L V^T the block returns
//   jacobian  J~ = [L^1/2 V^T; 0]             (so J~^T J~ = J^T J)
//   residual  r~ = [L^-1/2 V^T J^T r; e],      e = sqrt(r^T r - |L^-1/2 V^T J^T r|^2)
// (so J~^T r~ = J^T r and |r~|^2 = r^T r): the same steps and costs as one residual per
// row, without an N x p Jacobian in Ceres (memory and bandwidth). Residual-only
// evaluations return (0, ..., 0, |r|). Internal to the library.
#ifndef MAGCAL_SRC_SQUARE_ROOT_FORM_H_
#define MAGCAL_SRC_SQUARE_ROOT_FORM_H_

#include <ceres/ceres.h>

#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

namespace magcal::internal {

// Robustified residual of one row: r~ = sign(d) sqrt(rho(d^2)), so that 0.5 sum r~^2
// is the robust objective, and dr~/dd = rho'(d^2) |d| / sqrt(rho(d^2)) (-> 1 at d = 0).
inline void robustify(const ceres::LossFunction* loss, double d, double* residual,
                      double* derivative) {
  if (loss == nullptr) {
    *residual = d;
    *derivative = 1.0;
    return;
  }
  double rho[3];
  loss->Evaluate(d * d, rho);
  const double root = std::sqrt(rho[0]);
  *residual = std::copysign(root, d);
  *derivative = root > 0.0 ? rho[1] * std::abs(d) / root : std::sqrt(rho[1]);
}

// The block's p + 1 residuals into `residuals` and, unless null, its (p + 1) x p
// Jacobian, row-major, into `jacobian`, from the chunk's J^T J (p x p), J^T r (p) and
// r^T r (cost). A null jacobian: the residual-only form. False on a non-finite value.
inline bool square_root_form(const Eigen::Ref<const Eigen::MatrixXd>& jtj,
                             const Eigen::Ref<const Eigen::VectorXd>& jtr, double cost,
                             double* residuals, double* jacobian) {
  const Eigen::Index p = jtr.size();
  Eigen::Map<Eigen::VectorXd> out(residuals, p + 1);
  out.setZero();
  if (jacobian == nullptr) {
    out(p) = std::sqrt(cost);
    return std::isfinite(out(p));
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(jtj);
  const Eigen::VectorXd values = eigen.eigenvalues().cwiseMax(0.0);
  // Directions with no information in this chunk carry no gradient either (J^T r lies
  // in the range of J^T J); drop them below round-off.
  const double floor = 1e-14 * values.maxCoeff();
  const Eigen::VectorXd projected = eigen.eigenvectors().transpose() * jtr;
  Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> j(
      jacobian, p + 1, p);
  j.setZero();
  double explained = 0.0;
  for (Eigen::Index k = 0; k < p; ++k) {
    if (values(k) <= floor) continue;
    const double root = std::sqrt(values(k));
    j.row(k) = root * eigen.eigenvectors().col(k).transpose();
    out(k) = projected(k) / root;
    explained += out(k) * out(k);
  }
  out(p) = std::sqrt(std::max(0.0, cost - explained));
  return out.allFinite() && j.allFinite();
}

// The columns of a block's (p + 1) x p row-major Jacobian into Ceres' per-parameter-block
// Jacobians: block b takes the next sizes[b] columns; a null block is skipped.
template <int kBlocks>
void split_jacobian(
    const Eigen::Ref<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic,
                                         Eigen::RowMajor>>& jacobian,
    const int (&sizes)[kBlocks], double** jacobians) {
  using Rows = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  Eigen::Index start = 0;
  for (int b = 0; b < kBlocks; ++b) {
    if (jacobians[b] != nullptr) {
      Eigen::Map<Rows>(jacobians[b], jacobian.rows(), sizes[b]) =
          jacobian.middleCols(start, sizes[b]);
    }
    start += sizes[b];
  }
}

}  // namespace magcal::internal

#endif  // MAGCAL_SRC_SQUARE_ROOT_FORM_H_
