#include "hint_words.h"

#include <Eigen/Eigenvalues>
#include <array>
#include <cmath>

#include "magcal/coverage.h"

namespace magcal::logger {
namespace {

constexpr std::array<const char*, 3> kAxisNames = {"X", "Y", "Z"};

// The covered cells' centres lie on one circle (the device turned about one axis): the
// spread of the centres across it, against the next weakest, is below this. A flat turn
// on a table (+-20 degrees of tilt) covers a band whose centres give about 0.1.
constexpr double kCircleRatio = 0.15;
// The covered cells fill one hemisphere: fewer than kOneSidedFraction of them lie
// further than kBeyondCos (15 degrees) beyond the plane through the centre perpendicular
// to their mean direction (cells across that plane have their centres on either side).
constexpr double kOneSidedFraction = 0.05;
constexpr double kBeyondCos = -0.26;
// The neighbourhood of an axis: cells whose centre is within 60 degrees of it.
constexpr double kNearAxisCos = 0.5;

}  // namespace

std::string hint_words(const std::vector<bool>& covered) {
  const int cells = static_cast<int>(covered.size());
  std::vector<Eigen::Vector3d> centres;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (int i = 0; i < cells; ++i) {
    if (!covered[static_cast<std::size_t>(i)]) continue;
    centres.push_back(coverage_cell_centre(i, cells));
    mean += centres.back();
  }
  const int n = static_cast<int>(centres.size());
  if (n == cells) return "";
  if (n < kFewCells) return "turn it slowly through every orientation";

  // One hemisphere only: nothing on the far side of the mean direction.
  if (mean.norm() > 1e-9) {
    const Eigen::Vector3d m = mean.normalized();
    int beyond = 0;
    for (const Eigen::Vector3d& c : centres) beyond += c.dot(m) < kBeyondCos ? 1 : 0;
    if (beyond < kOneSidedFraction * n) return "turn it upside down";
  }

  // One circle: the centres' second moment has one small eigenvalue, along the axis the
  // device turned about. Roll it about the sensor axis most nearly in that circle's
  // plane (the least aligned with the turning axis).
  Eigen::Matrix3d moment = Eigen::Matrix3d::Zero();
  for (const Eigen::Vector3d& c : centres) moment += c * c.transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(moment / n);
  if (eigen.eigenvalues()(0) < kCircleRatio * eigen.eigenvalues()(1)) {
    const Eigen::Vector3d turned = eigen.eigenvectors().col(0);
    int axis = 0;
    for (int k = 1; k < 3; ++k) {
      if (std::abs(turned(k)) < std::abs(turned(axis)) - 1e-6) axis = k;  // ties: X first
    }
    return std::string("roll it about its ") + kAxisNames[axis] + " axis";
  }

  // Else the signed axis with the most empty cells about it.
  int best_count = -1;
  std::string best;
  for (int k = 0; k < 3; ++k) {
    for (const double sign : {1.0, -1.0}) {
      Eigen::Vector3d axis = Eigen::Vector3d::Zero();
      axis(k) = sign;
      int empty = 0;
      for (int i = 0; i < cells; ++i) {
        if (!covered[static_cast<std::size_t>(i)] &&
            coverage_cell_centre(i, cells).dot(axis) > kNearAxisCos) {
          ++empty;
        }
      }
      if (empty > best_count) {
        best_count = empty;
        best = std::string(sign > 0 ? "+" : "-") + kAxisNames[k];
      }
    }
  }
  return "point " + best + " along the field (down, north of the equator)";
}

const std::string& HintHold::update(const std::string& newest, double now_s) {
  if (!started_ || (newest != shown_ && now_s - since_s_ >= hold_s_)) {
    shown_ = newest;
    since_s_ = now_s;
    started_ = true;
  }
  return shown_;
}

}  // namespace magcal::logger
