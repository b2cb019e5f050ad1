#include "direction_balance.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "magcal/coverage.h"
#include "robust_statistics.h"

namespace magcal::internal {

Eigen::VectorXd direction_balance_weights(
    const Eigen::Ref<const Eigen::Matrix3Xd>& directions, const BalanceOptions& options) {
  const Eigen::Index n = directions.cols();
  Eigen::VectorXd weights = Eigen::VectorXd::Ones(n);
  std::vector<int> cell(static_cast<std::size_t>(n), -1);
  std::vector<double> count(static_cast<std::size_t>(options.cells), 0.0);
  for (Eigen::Index i = 0; i < n; ++i) {
    const double norm = directions.col(i).norm();
    if (!(norm > 0.0) || !std::isfinite(norm)) continue;
    const int c = coverage_cell(directions.col(i), options.cells);
    cell[static_cast<std::size_t>(i)] = c;
    count[static_cast<std::size_t>(c)] += 1.0;
  }
  std::vector<double> occupied;
  for (double c : count) {
    if (c > 0.0) occupied.push_back(c);
  }
  if (occupied.empty()) return weights;
  const double limit =
      options.cap * std::max(options.min_median_count, median_in_place(&occupied));
  for (Eigen::Index i = 0; i < n; ++i) {
    const int c = cell[static_cast<std::size_t>(i)];
    if (c < 0) continue;
    const double samples = count[static_cast<std::size_t>(c)];
    if (samples > limit) weights(i) = limit / samples;
  }
  return weights;
}

}  // namespace magcal::internal
