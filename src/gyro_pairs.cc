// The gyroscope's rotations between pairs of samples (gyro_pairs.h).
#include "gyro_pairs.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <deque>

namespace magcal::internal {
namespace {

// Exp of a rotation vector as a unit quaternion.
Eigen::Quaterniond exp_quaternion(const Eigen::Vector3d& v) {
  const double angle = v.norm();
  if (angle < 1e-12)
    return Eigen::Quaterniond(1.0, 0.5 * v.x(), 0.5 * v.y(), 0.5 * v.z());
  return Eigen::Quaterniond(Eigen::AngleAxisd(angle, v / angle));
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

double median_period(const std::vector<double>& time_s) {
  std::vector<double> steps;
  steps.reserve(time_s.size());
  for (std::size_t k = 1; k < time_s.size(); ++k)
    steps.push_back(time_s[k] - time_s[k - 1]);
  if (steps.empty()) return 0.0;
  const auto middle = steps.begin() + static_cast<std::ptrdiff_t>(steps.size() / 2);
  std::nth_element(steps.begin(), middle, steps.end());
  return *middle;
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
  out.median_period_s = median_period(time_s);
  const double max_step = options.max_gap_periods * out.median_period_s;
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
        orientation = (orientation * exp_quaternion(rate * dt)).normalized();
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
