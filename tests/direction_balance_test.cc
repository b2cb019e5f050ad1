#include "direction_balance.h"

#include <gtest/gtest.h>

#include <random>

namespace magcal::internal {
namespace {

Eigen::Matrix3Xd random_directions(Eigen::Index count, std::uint64_t seed) {
  std::mt19937_64 random(seed);
  std::normal_distribution<double> normal;
  Eigen::Matrix3Xd directions(3, count);
  for (Eigen::Index i = 0; i < count; ++i) {
    directions.col(i) =
        Eigen::Vector3d(normal(random), normal(random), normal(random)).normalized();
  }
  return directions;
}

// Evenly covered directions keep the white-noise fit: a cell exceeds twice the median
// count with Poisson probability under 0.5 % at every N, and only those lose weight.
TEST(DirectionBalance, EvenCoverageKeepsUnitWeights) {
  for (Eigen::Index n : {200, 800, 14326, 200000}) {
    const Eigen::VectorXd weights =
        direction_balance_weights(random_directions(n, 7 + n), BalanceOptions());
    const double lowered = static_cast<double>((weights.array() < 1.0).count());
    EXPECT_LT(lowered / static_cast<double>(n), 0.01) << n << " samples";
    EXPECT_GT(weights.minCoeff(), 0.5) << n << " samples";
  }
}

// A device resting in one direction for most of the log: that cell is brought down to
// `cap` median cells, the others keep weight 1.
TEST(DirectionBalance, LingeringCountsAsCapMedianCells) {
  const Eigen::Index moving = 14326;
  Eigen::Matrix3Xd directions(3, moving + 20000);
  directions.leftCols(moving) = random_directions(moving, 3);
  const Eigen::Vector3d rest = Eigen::Vector3d(0.3, -0.5, 0.8).normalized();
  directions.rightCols(20000).colwise() = rest;
  BalanceOptions options;
  const Eigen::VectorXd weights = direction_balance_weights(directions, options);
  // The median occupied cell holds about 14326 / 1600 = 9 samples.
  const double rest_total = weights.tail(20000).sum() + 0.0;
  EXPECT_GT(rest_total, 0.5 * options.cap * 9.0);
  EXPECT_LT(rest_total, 2.0 * options.cap * 9.0 + 20.0);
  EXPECT_GT(weights.head(moving).mean(), 0.99);
}

TEST(DirectionBalance, SamplesWithoutDirectionKeepUnitWeight) {
  Eigen::Matrix3Xd directions = random_directions(50, 1);
  directions.col(3).setZero();
  directions(0, 4) = std::nan("");
  const Eigen::VectorXd weights = direction_balance_weights(directions, BalanceOptions());
  EXPECT_EQ(weights(3), 1.0);
  EXPECT_EQ(weights(4), 1.0);
}

TEST(DirectionBalance, OptionsAreValidated) {
  std::string error;
  BalanceOptions options;
  EXPECT_TRUE(options.Validate(&error));
  options.cap = 0.5;
  EXPECT_FALSE(options.Validate(&error));
  EXPECT_NE(error.find("cap"), std::string::npos);
  options = BalanceOptions();
  options.cells = 0;
  EXPECT_FALSE(options.Validate(&error));
  EXPECT_NE(error.find("cells"), std::string::npos);
}

}  // namespace
}  // namespace magcal::internal
