// The start, weights and covariance conversion of the sensor-aided fits (aided_start.h).
#include "aided_start.h"

#include "algebraic_fit.h"
#include "direction_balance.h"

namespace magcal::internal {

std::optional<Ellipsoid> joint_start(const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
                                     const FitSummary& magnitude_only,
                                     const FitOptions& options) {
  const bool has_calibration =
      magnitude_only.ok() || magnitude_only.status == FitStatus::kHeadingErrorTooLarge ||
      magnitude_only.status == FitStatus::kIllConditioned;
  if (has_calibration && magnitude_only.calibration.Validate(nullptr)) {
    Ellipsoid start;
    start.centre = magnitude_only.calibration.offset;
    const Eigen::Matrix3d shape = magnitude_only.calibration.ellipsoid_shape();
    start.shape = 0.5 * (shape + shape.transpose());
    return start;
  }
  for (const Model model : {Model::kSymmetric, Model::kSphere}) {
    const AlgebraicFit start = algebraic_start(raw, model, options);
    if (start.status == FitStatus::kOk) return Ellipsoid(start);
  }
  return std::nullopt;
}

Eigen::VectorXd joint_weights(const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
                              const Ellipsoid& start, const FitSummary& magnitude_only,
                              const FitOptions& options) {
  Eigen::VectorXd weights = Eigen::VectorXd::Ones(raw.cols());
  if (options.weighting == Weighting::kDirectionBalanced) {
    Eigen::Matrix3Xd directions;
    project_all(raw, start, nullptr, &directions);
    weights = direction_balance_weights(directions, options.balance);
  }
  for (const auto* left_out :
       {&magnitude_only.outlier_indices, &magnitude_only.saturated_indices}) {
    for (const std::int64_t i : *left_out) {
      if (i >= 0 && i < weights.size()) weights(i) = 0.0;
    }
  }
  return weights;
}

Matrix9d theta_covariance_of(const Eigen::MatrixXd& joint, const Eigen::Matrix3d& shape) {
  Matrix9d jacobian = Matrix9d::Identity();
  for (int k = 0; k < 6; ++k) {
    const Eigen::Matrix3d basis = symmetric_from_upper(Vector6d::Unit(k));
    jacobian.block<6, 1>(3, 3 + k) = upper_triangle(-shape * basis * shape);
  }
  return jacobian * joint.topLeftCorner<9, 9>() * jacobian.transpose();
}

}  // namespace magcal::internal
