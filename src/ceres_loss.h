// The robust loss of magcal::Loss as a Ceres loss function: shared by the refinement
// (refine.cc) and the joint fit (gravity_fit.cc). Internal: it includes Ceres.
#ifndef MAGCAL_SRC_CERES_LOSS_H_
#define MAGCAL_SRC_CERES_LOSS_H_

#include <ceres/loss_function.h>

#include <memory>

#include "magcal/fit.h"

namespace magcal::internal {

// Huber or Cauchy at `scale` (in the residual's units), or null for Loss::kNone (plain
// least squares, which Ceres takes as a null loss).
inline std::unique_ptr<ceres::LossFunction> make_loss(Loss loss, double scale) {
  switch (loss) {
    case Loss::kHuber:
      return std::make_unique<ceres::HuberLoss>(scale);
    case Loss::kCauchy:
      return std::make_unique<ceres::CauchyLoss>(scale);
    default:
      return nullptr;
  }
}

}  // namespace magcal::internal

#endif  // MAGCAL_SRC_CERES_LOSS_H_
