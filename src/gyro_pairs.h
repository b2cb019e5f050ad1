// The gyroscope's rotations between pairs of samples, for the gyroscope-aided fit
// (gyro_fit.h; docs/gyroscope.md, "Pairs").
//
// The gyroscope's rate, less a bias beta0, is integrated sample to sample by the
// trapezoid rule into orientations C_k (the body at sample k in the frame of the first
// sample of its stretch): C_k+1 = C_k Exp(((w_k + w_k+1) / 2 - beta0) dt_k). Between
// samples i < j the body turned by C_i^T C_j, so a field fixed in the world, seen in
// the body, turns by
//   turn_ij = C_j^T C_i:   h_j = turn_ij h_i.
// A change of the bias by d moves every step's rate by -d; to first order
//   turn_ij(beta0 + d) = Exp(J_ij d) turn_ij,   J_ij = C_j^T sum_{k=i}^{j-1} C_k+1 dt_k
// (each step's perturbation carried to the end of the pair, the small-angle Jacobian of
// one step taken as the identity: its error is O(|w dt|^2 / 12), 3e-3 at 10 rad/s and
// 70 Hz).
//
// A pair is the sample i and the first j with t_j - t_i >= pair_seconds, both in one
// stretch: a stretch ends at a missing gyroscope reading (NaN) or a step longer than
// max_gap_s (the rotation across it is lost), and pairs leave out
// samples of zero weight (outliers). At most max_pairs pairs, their first samples evenly
// spaced through the log, each weighted by the stride: neighbouring pairs share most of
// their path and their error, so a subset holds nearly all of the information, and the
// fit stays the one where every sample begins a pair.
#ifndef MAGCAL_SRC_GYRO_PAIRS_H_
#define MAGCAL_SRC_GYRO_PAIRS_H_

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

namespace magcal::internal {

struct GyroPair {
  Eigen::Index i = 0, j = 0;                                // the samples, i < j
  Eigen::Matrix3d turn = Eigen::Matrix3d::Identity();       // C_j^T C_i at beta0
  Eigen::Matrix3d bias_jacobian = Eigen::Matrix3d::Zero();  // J_ij
  double angle_rad = 0.0;                                   // the rotation angle of turn
  // How many samples the pair stands for: the stride between the first samples of the
  // pairs kept (max_pairs), so that the rotation rows weigh as if every sample began a
  // pair, however many are kept.
  double weight = 1.0;
};

struct GyroPairOptions {
  double pair_seconds = 1.0;
  // A step longer than this, seconds, breaks a stretch. 0.1: the trapezoid rule's error
  // over a step of a hand's motion (1-3 rad/s, 5 rad/s^2) is then below 1e-3 rad, and a
  // log whose sampling comes in bursts (the HMC5883L log's 2 ms steps and 33 ms pauses,
  // its gyroscope interpolated from its own file) keeps its pairs; across a longer step
  // the rotation is lost.
  double max_gap_s = 0.1;
  // 3000: neighbouring pairs share most of their path (a 1 s pair spans 100 samples at
  // 100 Hz), so more add little (BROAD trial 02: 0.74-0.89 deg from 2000 to 5000, the
  // subset's own scatter) and cost time.
  std::int64_t max_pairs = 3000;
};

struct GyroPairs {
  std::vector<GyroPair> pairs;  // sorted by i
  std::string error;            // non-empty: the time column is unusable (says where)
};

// The pairs of raw's samples (gyro 3 x N in rad/s, NaN where missing; time_s N entries;
// weights N, zero = left out) at the bias beta0. Sizes must agree (the caller checks).
// A time column that is not finite or goes backwards, or repeats a time stamp, gives
// `error` naming the sample (0-based index) and no pairs.
GyroPairs make_gyro_pairs(const Eigen::Ref<const Eigen::Matrix3Xd>& gyro,
                          const std::vector<double>& time_s,
                          const Eigen::Ref<const Eigen::VectorXd>& weights,
                          const Eigen::Vector3d& beta0, const GyroPairOptions& options);

}  // namespace magcal::internal

#endif  // MAGCAL_SRC_GYRO_PAIRS_H_
