// Sums of outer products over rows added one at a time: the normal equations, J^T J and
// the information matrices of the fits. The rows are gathered into a chunk on the stack
// and added as one matrix product when it is full: a rank-1 update per row is several
// times slower, and keeping every row would cost 8 kRows B per sample. The unweighted sum
// is a rank-k update of its lower triangle (Eigen's triangular product kernel: on 9 rows
// a quarter faster than the full product, on 4 rows as fast), mirrored when read.
#ifndef MAGCAL_SRC_GRAM_SUM_H_
#define MAGCAL_SRC_GRAM_SUM_H_

#include <Eigen/Core>
#include <array>
#include <cassert>

namespace magcal::internal {

// The sums over rows g_i (kRows x 1), kChunk rows per product:
//  - kWeights = 0: gram() = sum_i g_i g_i^T, and rhs() = sum_i r_i g_i when every row
//    came with a target r_i (the normal equations of a linear least-squares problem);
//  - kWeights > 0: gram(k) = sum_i w_ik g_i g_i^T for k < kWeights, each row added with
//    its kWeights weights (e.g. w_i and w_i^2 for a sandwich's information and its
//    squared-weight twin), as (w_ik g_i) g_i^T without a square root.
// The accessors add the rows still in the chunk first. Memory: ((1 + kWeights) kRows + 1)
// kChunk doubles, on the stack for a local.
template <int kRows, int kChunk, int kWeights = 0>
class GramSum {
 public:
  using Row = Eigen::Matrix<double, kRows, 1>;
  using Matrix = Eigen::Matrix<double, kRows, kRows>;
  using Weights = std::array<double, kWeights>;

  GramSum() {
    for (Matrix& gram : gram_) gram.setZero();
  }

  // Precondition: no row of the sum is added with a target.
  void add(const Row& g) {
    static_assert(kWeights == 0, "a weighted sum takes the weights of every row");
    assert(!targeted_);
    untargeted_ = true;
    push(g);
  }

  // Precondition: every row of the sum is added with a target.
  void add(const Row& g, double target) {
    static_assert(kWeights == 0, "targets are for the unweighted sum");
    assert(!untargeted_);
    targeted_ = true;
    targets_(filled_) = target;
    push(g);
  }

  void add_weighted(const Row& g, const Weights& weights) {
    static_assert(kWeights > 0, "an unweighted sum takes no weights");
    for (int k = 0; k < kWeights; ++k) weighted_[k].col(filled_) = weights[k] * g;
    push(g);
  }

  // Adds the rows in the chunk to the sums.
  void flush() {
    if (filled_ == 0) return;
    const auto rows = rows_.leftCols(filled_);
    if constexpr (kWeights == 0) {
      gram_[0].template selfadjointView<Eigen::Lower>().rankUpdate(rows);
      mirrored_ = false;
      if (targeted_) rhs_.noalias() += rows * targets_.head(filled_);
    } else {
      for (int k = 0; k < kWeights; ++k) {
        gram_[k].noalias() += weighted_[k].leftCols(filled_) * rows.transpose();
      }
    }
    filled_ = 0;
  }

  const Matrix& gram(int k = 0) {
    assert(k >= 0 && k < (kWeights > 0 ? kWeights : 1));
    flush();
    if constexpr (kWeights == 0) {
      if (!mirrored_) {
        gram_[0] = Matrix(gram_[0].template selfadjointView<Eigen::Lower>());
        mirrored_ = true;
      }
    }
    return gram_[k];
  }

  // Zero when no row came with a target.
  const Row& rhs() {
    flush();
    return rhs_;
  }

 private:
  void push(const Row& g) {
    rows_.col(filled_) = g;
    if (++filled_ == kChunk) flush();
  }

  std::array<Matrix, (kWeights > 0 ? kWeights : 1)> gram_;
  Row rhs_ = Row::Zero();
  Eigen::Matrix<double, kRows, kChunk> rows_;
  std::array<Eigen::Matrix<double, kRows, kChunk>, kWeights> weighted_;
  Eigen::Matrix<double, kChunk, 1> targets_;
  int filled_ = 0;
  bool targeted_ = false, untargeted_ = false;
  bool mirrored_ = true;  // kWeights = 0: the upper triangle copied from the lower
};

}  // namespace magcal::internal

#endif  // MAGCAL_SRC_GRAM_SUM_H_
