// The gyroscope-aided fit's rows with analytic Jacobians, a chunk of samples per Ceres
// residual block (square_root_form.h). Internal to gyro_fit.cc and its tests.
//
// Parameters (kGyroParameters = 13): b (3), W's upper triangle (6, xx xy xz yy yz zz as
// gravity_residuals.h), the magnetometer's timing offset delta (1, s), the gyroscope's
// bias beta (3, rad/s).
//
// Rows, each divided by its noise and robustified (square_root_form.h's robustify):
//  - magnitude, every sample of weight w_i > 0: MagnitudeResidual (gravity_residuals.h)
//    with target 1 and sigma_m: (|W (m_i - b)| - 1) / (sigma_m |W h^_i|) times sqrt(w_i);
//  - rotation, every pair (gyro_pairs.h), 3 rows: (v_j - Q v_i) / sigma_r times
//    sqrt(the pair's weight), with
//    v = W (m - b) and
//      Q = Exp(-w~_j delta) Exp(J_ij (beta - beta0)) turn_ij Exp(w~_i delta),
//    w~ = w - beta the bias-corrected rate at the sample. The magnetometer's sample k
//    holds the field at t_k + delta, when the body is C(t_k) Exp(w~_k delta): the
//    exponentials carry the pair's end points from the gyroscope's times to the
//    magnetometer's.
// The Jacobian of Exp at these small angles (|J d| and |w delta| below 0.1 rad) is
// taken as the identity; the residuals are exact, and the fit re-integrates the pairs
// at its bias between solves, so the fixed point is the exact one.
#ifndef MAGCAL_SRC_GYRO_FIT_COST_H_
#define MAGCAL_SRC_GYRO_FIT_COST_H_

#include <ceres/ceres.h>

#include <Eigen/Core>
#include <vector>

#include "gyro_pairs.h"

namespace magcal::internal {

constexpr int kGyroParameters = 13;
using GyroRow = Eigen::Matrix<double, kGyroParameters, 1>;
using GyroMatrix = Eigen::Matrix<double, kGyroParameters, kGyroParameters>;

// The estimate in the blocks Ceres sees.
struct GyroParameters {
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();
  Eigen::Matrix<double, 6, 1> upper;  // W's upper triangle
  double delay = 0.0;                 // s
  Eigen::Vector3d bias = Eigen::Vector3d::Zero();

  Eigen::Matrix3d soft_iron() const;
  GyroRow vector() const;  // (b, upper, delta, beta)
};

// The magnitude rows' cost (sigma_m = 1, no loss) as a quadratic about theta0 = (b, W
// upper 6):
//   sum_i w_i d_i(theta)^2 ~ cost0 + 2 gradient' D + D' hessian D,   D = theta - theta0,
// with the rows' J^T J as the hessian (Gauss-Newton). The solves use it in place of the
// rows, one pass over the samples per round instead of one per evaluation: the
// gyroscope moves the fit by a fraction of a degree from the magnitude-only start, and
// each round re-expands about the last round's estimate, where it holds to second order.
struct MagnitudeQuadratic {
  Eigen::Matrix<double, 9, 1> theta0 = Eigen::Matrix<double, 9, 1>::Zero();
  Eigen::Matrix<double, 9, 1> gradient = Eigen::Matrix<double, 9, 1>::Zero();
  Eigen::Matrix<double, 9, 9> hessian = Eigen::Matrix<double, 9, 9>::Zero();
  double cost0 = 0.0;
};

// What the rows read, fixed for a solve.
struct GyroCostInput {
  const Eigen::Ref<const Eigen::Matrix3Xd>* raw = nullptr;
  const Eigen::Ref<const Eigen::Matrix3Xd>* gyro = nullptr;  // rad/s
  const Eigen::Ref<const Eigen::VectorXd>* weights = nullptr;
  const std::vector<GyroPair>* pairs = nullptr;  // sorted by i, integrated at beta0
  Eigen::Vector3d beta0 = Eigen::Vector3d::Zero();
  double sigma_m = 0.0;                       // raw units
  double sigma_r = 0.0;                       // unit field
  const ceres::LossFunction* loss = nullptr;  // on the scaled rows; nullptr: none
  // When set, the solve's magnitude term (add_gyro_residuals) is this quadratic over
  // sigma_m^2 instead of the rows.
  const MagnitudeQuadratic* quadratic = nullptr;
};

// The quadratic of the magnitude rows of input about p (input.sigma_m and loss unused).
MagnitudeQuadratic magnitude_quadratic(const GyroCostInput& input,
                                       const GyroParameters& p);

// One pair's scaled, unrobustified 3 rows and their 3 x 13 Jacobian (exposed for the
// derivative test).
Eigen::Vector3d rotation_rows(const GyroCostInput& input, const GyroPair& pair,
                              const GyroParameters& p,
                              Eigen::Matrix<double, 3, kGyroParameters>* jacobian);

// The (robustified) J^T J, J^T r and cost over the samples [begin, end) and the pairs
// whose first sample lies there (pairs [pair_begin, pair_end)). jtj and jtr may be null.
// False on a non-finite value.
bool accumulate_gyro_normal_equations(const GyroCostInput& input, Eigen::Index begin,
                                      Eigen::Index end, std::size_t pair_begin,
                                      std::size_t pair_end, const GyroParameters& p,
                                      GyroMatrix* jtj, GyroRow* jtr, double* cost);

// The two terms of the time-block sandwich in one pass over the rows: the information
// sum_b J_b^T J_b (robustified, as the solve's) and sum_b g_b g_b^T, g_b = J_b^T r_b,
// over `blocks` consecutive time blocks (by sample index; a pair in the block of its
// first sample). False on a non-finite value.
bool gyro_sandwich_terms(const GyroCostInput& input, const GyroParameters& p, int blocks,
                         GyroMatrix* information, GyroMatrix* outer);

// Adds every row to problem, about 1024 samples (and their pairs) per residual block, on
// the blocks (offset, upper, delay, bias) of p; with input.quadratic, the pairs alone,
// 256 per block, and the quadratic. The input must outlive the problem.
void add_gyro_residuals(const GyroCostInput& input, GyroParameters* p,
                        ceres::Problem* problem);

}  // namespace magcal::internal

#endif  // MAGCAL_SRC_GYRO_FIT_COST_H_
