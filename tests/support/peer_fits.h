// The calibration methods issue 12 compares magcal with, each written from its published
// description, each returning a calibration in magcal's model (calibration.h):
//   h = W (m - b),  W symmetric positive definite, det(W) = 1,
//   field_strength = the fitted radius in raw units,
// so that every method's output is judged by the same metrics (real_trial.h).
//
//   algebraic         magcal's own algebraic ellipsoid fit (the start of its pipeline),
//                     through the public API: fit() with FitOptions::refine = false.
//   calibrated-space  minimise sum (|W (m_i - b)| - 1)^2 over symmetric W (6) and b (3)
//                     by Levenberg-Marquardt from the algebraic fit: the residual lives
//                     in calibrated space, so it weights each sample by the local
//                     stretch of W rather than by distance in raw space.
//   MotionCal-like    PJRC MotionCal's scheme: a 650-sample buffer thinned by replacing
//                     one of the closest pair, then a 10-parameter quadric by the
//                     smallest eigenvector of its scatter matrix.
//   magcal (current)  magcal::fit() with its defaults (time weighting: every sample
//                     counts once).
//
// Nothing here needs GoogleTest or Ceres: bench/real_trials.cc uses it too.
#ifndef MAGCAL_TESTS_SUPPORT_PEER_FITS_H_
#define MAGCAL_TESTS_SUPPORT_PEER_FITS_H_

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "magcal/calibration.h"
#include "magcal/fit.h"

namespace magcal::test_support {

struct PeerFit {
  std::string method;  // "algebraic", "calibrated-space", "MotionCal-like", ...
  // The calibration can be evaluated: finite, W positive definite. When false, message
  // says why and calibration must not be used.
  bool usable = false;
  // The method itself accepts it. Only magcal refuses a calibration it computed (for
  // coverage, conditioning or heading error); it is then usable but not accepted, and
  // message gives magcal's status and reason.
  bool accepted = false;
  std::string message;
  Calibration calibration;
  // The predicted RMS heading error the method reports, degrees; NaN when it reports
  // none (every peer but magcal).
  double predicted_heading_error_deg = std::numeric_limits<double>::quiet_NaN();
  int iterations = 0;  // solver iterations (calibrated-space, magcal), else 0
};

// magcal's algebraic fit: fit() with refine = false and its verdict gates opened
// (min_coverage 0, no heading-error limit), so the calibration always comes back when
// the algebraic fit itself succeeds. raw: 3 x N, any units.
PeerFit algebraic_peer(const Eigen::Ref<const Eigen::Matrix3Xd>& raw);

// Calibrated-space parameters p = (b_x, b_y, b_z, W_xx, W_xy, W_xz, W_yy, W_yz, W_zz),
// the order of FitSummary::covariance, with W scaled so that |h| = 1.
using CalibratedSpaceParameters = Eigen::Matrix<double, 9, 1>;

// The calibrated-space residual r = |W (m - b)| - 1 for one raw sample m, templated on
// the scalar so that a test can differentiate it automatically (ceres::Jet).
struct CalibratedSpaceResidual {
  Eigen::Vector3d raw;

  template <typename T>
  bool operator()(const T* p, T* residual) const {
    const T d[3] = {T(raw(0)) - p[0], T(raw(1)) - p[1], T(raw(2)) - p[2]};
    const T h[3] = {p[3] * d[0] + p[4] * d[1] + p[5] * d[2],
                    p[4] * d[0] + p[6] * d[1] + p[7] * d[2],
                    p[5] * d[0] + p[7] * d[1] + p[8] * d[2]};
    using std::sqrt;
    residual[0] = sqrt(h[0] * h[0] + h[1] * h[1] + h[2] * h[2]) - T(1.0);
    return true;
  }
};

// The same residual in double, with its hand-written Jacobian dr/dp (row of 9):
//   dr/db = -W u,  dr/dW_jk = u_j d_k + u_k d_j (j != k), u_j d_j (j == k),
// with d = m - b, h = W d, u = h / |h|. Precondition: h != 0.
double calibrated_space_residual(const CalibratedSpaceParameters& p,
                                 const Eigen::Vector3d& raw,
                                 CalibratedSpaceParameters* J_residual_parameters);

struct CalibratedSpaceOptions {
  // Levenberg-Marquardt from the algebraic start converges in under 10 iterations on
  // the BROAD trials and the simulator's scenarios; 100 leaves a wide margin.
  int max_iterations = 100;
  // Stop when an accepted step lowers the cost by less than this fraction, or moves the
  // parameters by less than this fraction of their norm. 1e-12: a few hundred times
  // double round-off of a sum over 10^4 samples.
  double relative_tolerance = 1e-12;
};

// The calibrated-space fit, started from algebraic_peer(raw). Not usable when the
// algebraic start fails, the solver cannot lower the cost from a non-converged point
// within max_iterations, or W is not positive definite.
PeerFit calibrated_space_peer(const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
                              const CalibratedSpaceOptions& options = {});

struct MotionCalOptions {
  // MotionCal's MAGBUFFSIZE.
  int buffer_size = 650;
  // The quadric fit works on (m - first buffered sample) / scale: MotionCal's DEFAULTB,
  // the typical Earth field, 50 uT. raw must then be in uT.
  double scale_uT = 50.0;
  // Seed of the coin that picks which sample of the closest pair is replaced
  // (std::mt19937_64, one draw per replacement).
  std::uint64_t seed = 1;
};

// MotionCal's buffer, as column indices into raw (3 x N): while it holds fewer than
// buffer_size samples each new sample is added; once full, each new sample replaces one
// of the two closest buffered samples (Euclidean distance in raw space; the first pair
// (i, j), i < j, in index order on ties), the coin choosing which. Slot order: entry k is
// the sample in buffer slot k. Each slot's nearest neighbour is kept, so a replacement
// costs O(buffer_size) plus O(buffer_size) for each slot whose nearest neighbour was the
// replaced sample.
std::vector<Eigen::Index> motioncal_buffer(const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
                                           int buffer_size, std::uint64_t seed);

// The 10-parameter quadric fit of samples (3 x K, uT), K >= 10: with p = (m - samples
// col 0) / scale_uT, the unit vector v minimising sum (v . z(p))^2 for
//   z(p) = (p_x^2, 2 p_x p_y, 2 p_x p_z, p_y^2, 2 p_y p_z, p_z^2, p_x, p_y, p_z, 1),
// i.e. the eigenvector of the smallest eigenvalue of sum z z^T; A = [v0 v1 v2; v1 v3 v4;
// v2 v4 v5] (sign chosen so det A > 0), centre = -0.5 A^-1 (v6, v7, v8), W = the
// symmetric square root of A normalised to det 1. Not usable when A is not positive
// definite or the quadric has no real points (not an ellipsoid).
PeerFit quadric10_fit(const Eigen::Ref<const Eigen::Matrix3Xd>& samples, double scale_uT);

// MotionCal-like: quadric10_fit of the samples motioncal_buffer keeps.
PeerFit motioncal_peer(const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
                       const MotionCalOptions& options = {});

// magcal::fit() with FitOptions(): accepted when it accepts; usable also when it refuses
// with kIllConditioned or kHeadingErrorTooLarge (the calibration is then filled for
// diagnosis, and what it would have given is still worth measuring). Named
// "magcal, magnetometer only".
PeerFit magcal_current_peer(const Eigen::Ref<const Eigen::Matrix3Xd>& raw);
// The same on a whole log, fit(const Samples&): with its gyroscope, accelerometer and
// time when it has them (docs/gyroscope.md, gravity.md). Named "magcal (current)".
PeerFit magcal_log_peer(const Samples& samples);

}  // namespace magcal::test_support

#endif  // MAGCAL_TESTS_SUPPORT_PEER_FITS_H_
