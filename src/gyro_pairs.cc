// The gyroscope's rotations between pairs of samples (gyro_pairs.h).
#include "gyro_pairs.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <deque>

namespace magcal::internal {
namespace {

// Exp of a rotation vector as a unit quaternion, (cos(t / 2), (sin(t / 2) / t) v) with
// t = |v|. One per sample, nearly all small (|w dt| a few hundredths of a radian):
// below 0.1 rad both from their Taylor series to t^8, whose next terms are below 1e-19,
// round-off, without the sincos and the division by t.
Eigen::Quaterniond exp_quaternion(const Eigen::Vector3d& v) {
  const double t2 = v.squaredNorm();
  double cosine, sinc;  // cos(t / 2) and sin(t / 2) / t
  if (t2 < 0.01) {
    constexpr double c1 = -1.0 / 8, c2 = 1.0 / 384, c3 = -1.0 / 46080,
                     c4 = 1.0 / 10321920;
    constexpr double s1 = -1.0 / 48, s2 = 1.0 / 3840, s3 = -1.0 / 645120,
                     s4 = 1.0 / 185794560;
    cosine = 1.0 + t2 * (c1 + t2 * (c2 + t2 * (c3 + t2 * c4)));
    sinc = 0.5 + t2 * (s1 + t2 * (s2 + t2 * (s3 + t2 * s4)));
  } else {
    const double t = std::sqrt(t2);
    cosine = std::cos(0.5 * t);
    sinc = std::sin(0.5 * t) / t;
  }
  return Eigen::Quaterniond(cosine, sinc * v.x(), sinc * v.y(), sinc * v.z());
}

// Empty when the time column is finite and strictly increasing, else where it is not.
std::string time_error(const std::vector<double>& time_s) {
  for (std::size_t k = 0; k < time_s.size(); ++k) {
    char text[200];
    if (!std::isfinite(time_s[k])) {
      std::snprintf(text, sizeof(text), "the time of sample %zu is not a number", k);
      return text;
    }
    if (k > 0 && !(time_s[k] > time_s[k - 1])) {
      std::snprintf(text, sizeof(text),
                    "the time column does not increase at sample %zu (%.9g s after "
                    "%.9g s): the gyroscope's rotation between samples needs their times",
                    k, time_s[k], time_s[k - 1]);
      return text;
    }
  }
  return "";
}

// A pair begun at sample i: the orientation and the running sum there.
struct Pending {
  Eigen::Index i;
  Eigen::Matrix3d orientation;
  Eigen::Matrix3d sum;
};

}  // namespace

GyroPairs make_gyro_pairs(const Eigen::Ref<const Eigen::Matrix3Xd>& gyro,
                          const std::vector<double>& time_s,
                          const Eigen::Ref<const Eigen::VectorXd>& weights,
                          const Eigen::Vector3d& beta0, const GyroPairOptions& options) {
  GyroPairs out;
  out.error = time_error(time_s);
  if (!out.error.empty()) return out;
  const auto n = static_cast<Eigen::Index>(time_s.size());
  const double max_step = options.max_gap_s;
  const Eigen::Index stride = std::max<Eigen::Index>(
      1, (n + options.max_pairs - 1) / std::max<std::int64_t>(1, options.max_pairs));
  // pair_seconds less a round-off allowance: times i / rate are a second apart to within
  // a few ulps either way.
  const double reach = options.pair_seconds * (1.0 - 1e-9);
  std::deque<Pending> pending;
  Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();
  Eigen::Matrix3d now = Eigen::Matrix3d::Identity();  // orientation's matrix
  Eigen::Matrix3d sum = Eigen::Matrix3d::Zero();
  for (Eigen::Index k = 0; k < n; ++k) {
    const bool finite = gyro.col(k).allFinite();
    if (k > 0) {
      const double dt = time_s[k] - time_s[k - 1];
      if (!finite || !gyro.col(k - 1).allFinite() || dt > max_step) {
        pending.clear();  // a new stretch
        orientation.setIdentity();
        now.setIdentity();
        sum.setZero();
      } else {
        const Eigen::Vector3d rate = 0.5 * (gyro.col(k - 1) + gyro.col(k)) - beta0;
        orientation = orientation * exp_quaternion(rate * dt);
        // Back to unit norm: a product of unit quaternions is one to a few ulps, where
        // the first-order step (3 - |q|^2) / 2 is exact to round-off, without the
        // square root and the division of normalized().
        orientation.coeffs() *= 0.5 * (3.0 - orientation.squaredNorm());
        now = orientation.toRotationMatrix();
        sum += now * dt;
      }
    }
    while (!pending.empty() && time_s[k] - time_s[pending.front().i] >= reach) {
      const Pending& begun = pending.front();
      if (weights(k) > 0.0) {
        GyroPair pair;
        pair.i = begun.i;
        pair.j = k;
        pair.turn = now.transpose() * begun.orientation;
        pair.bias_jacobian = now.transpose() * (sum - begun.sum);
        pair.angle_rad = Eigen::AngleAxisd(pair.turn).angle();
        pair.weight = static_cast<double>(stride);
        out.pairs.push_back(pair);
      }
      pending.pop_front();
    }
    if (k % stride == 0 && finite && weights(k) > 0.0) pending.push_back({k, now, sum});
  }
  return out;
}

}  // namespace magcal::internal
