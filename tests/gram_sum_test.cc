#include "gram_sum.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>

namespace magcal::internal {
namespace {

constexpr std::uint64_t kSeed = 23;
constexpr int kTrials = 20;
constexpr int kChunk = 8;
// Row counts around the chunk's: none, part of one, exactly one, several and a rest.
constexpr int kCounts[] = {0, 1, kChunk - 1, kChunk, kChunk + 1, 5 * kChunk + 3};
// The chunked sums add the same terms as the direct ones in another order: their
// difference is below n eps max|term| per entry, and the terms (products of two standard
// normals, times weights below 2 or 4) stay well below 100.
constexpr double kTolerancePerRow = 100 * 2.3e-16;

using Sum = GramSum<4, kChunk>;
using WeightedSum = GramSum<4, kChunk, 2>;

template <typename A, typename B>
double max_difference(const A& a, const B& b) {
  return (a - b).cwiseAbs().maxCoeff();
}

TEST(GramSum, MatchesTheSumsOfOuterProducts) {
  std::mt19937_64 random(kSeed);
  std::normal_distribution<double> normal;
  std::uniform_real_distribution<double> uniform(0.0, 2.0);
  for (int trial = 0; trial < kTrials; ++trial) {
    for (const int count : kCounts) {
      Sum plain, targeted;
      WeightedSum weighted;
      Sum::Matrix gram = Sum::Matrix::Zero(), gram_w = gram, gram_ww = gram;
      Sum::Row rhs = Sum::Row::Zero();
      for (int i = 0; i < count; ++i) {
        Sum::Row g;
        for (int k = 0; k < g.size(); ++k) g(k) = normal(random);
        const double r = normal(random), w = uniform(random);
        plain.add(g);
        if (i == count / 2) plain.gram();  // read part-way: only the order changes
        targeted.add(g, r);
        weighted.add_weighted(g, {w, w * w});
        gram += g * g.transpose();
        gram_w += w * g * g.transpose();
        gram_ww += w * w * g * g.transpose();
        rhs += r * g;
      }
      const double tolerance = kTolerancePerRow * std::max(1, count);
      SCOPED_TRACE(count);
      EXPECT_LE(max_difference(plain.gram(), gram), tolerance);
      EXPECT_LE(max_difference(targeted.gram(), gram), tolerance);
      EXPECT_LE(max_difference(targeted.rhs(), rhs), tolerance);
      EXPECT_LE(max_difference(weighted.gram(0), gram_w), tolerance);
      EXPECT_LE(max_difference(weighted.gram(1), gram_ww), tolerance);
      EXPECT_TRUE(plain.rhs().isZero(0.0));  // no targets
    }
  }
}

}  // namespace
}  // namespace magcal::internal
