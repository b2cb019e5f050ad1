// The start, weights and covariance conversion of the sensor-aided fits (aided_start.h).
#include "aided_start.h"

#include <cmath>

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

void set_aided_calibration(const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
                           const Eigen::Vector3d& offset,
                           const Eigen::Matrix3d& soft_iron, const FitOptions& options,
                           FitSummary* summary) {
  const Eigen::Matrix3d shape = soft_iron.inverse();  // unit field
  const bool field_given = options.field_strength.has_value();
  Calibration& c = summary->calibration;
  c = calibration_from(offset, 0.5 * (shape + shape.transpose()), field_given,
                       options.field_strength.value_or(0.0));
  c.raw_units = options.raw_units;
  c.field_units = field_given ? options.field_units : options.raw_units;
  const Eigen::ArrayXd magnitudes = c.apply_batch(raw).colwise().norm().array();
  summary->rms_after = std::sqrt((magnitudes - c.field_strength).square().mean());
  summary->rms_after_percent = 100.0 * summary->rms_after / c.field_strength;
}

Eigen::Matrix3Xd aided_directions(const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
                                  const Eigen::Vector3d& offset,
                                  const Eigen::Matrix3d& soft_iron,
                                  const Eigen::VectorXd& weights) {
  Eigen::Matrix3Xd directions = soft_iron * (raw.colwise() - offset);
  directions.colwise().normalize();
  for (Eigen::Index i = 0; i < weights.size(); ++i) {
    if (!(weights(i) > 0.0)) directions.col(i).setZero();
  }
  return directions;
}

}  // namespace magcal::internal
