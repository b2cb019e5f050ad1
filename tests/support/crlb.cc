#include "support/crlb.h"

#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

namespace magcal::test_support {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kRadiansPerDegree = kPi / 180.0;
// Invertibility guard for the bound: far below any well-posed problem's 1e-6..1e-2 and
// above round-off of the 9 x 9 scaled information (1e-16).
constexpr double kBoundMinReciprocalCondition = 1e-14;

}  // namespace

double effective_sigma(double noise_sigma, double quantisation) {
  return std::sqrt(noise_sigma * noise_sigma + quantisation * quantisation / 12.0);
}

internal::Vector9d theta_of(const Calibration& calibration) {
  return internal::theta_from(calibration.offset, internal::shape_of(calibration));
}

Bound cramer_rao_bound(const Calibration& truth,
                       const Eigen::Ref<const Eigen::Matrix3Xd>& directions, double sigma,
                       Model model, bool field_given) {
  Bound bound;
  const Eigen::Matrix3d shape = internal::shape_of(truth);
  const internal::Matrix9d information =
      internal::information_matrix(truth.offset, shape, directions);
  bound.ok = internal::theta_covariance(
      information, internal::model_basis(model, shape), sigma,
      kBoundMinReciprocalCondition, &bound.theta_covariance, &bound.reciprocal_condition);
  bound.field_given = field_given;
  bound.direction_form = internal::direction_error_quadratic_form(shape);
  if (!bound.ok) {
    const double infinity = std::numeric_limits<double>::infinity();
    bound.theta_covariance.setConstant(infinity);
    bound.calibration_covariance.setConstant(infinity);
    bound.theta_mse = infinity;
    bound.direction_error_deg = infinity;
    return bound;
  }
  bound.calibration_covariance = internal::calibration_covariance(
      shape, bound.theta_covariance, field_given, truth.field_strength);
  bound.theta_mse = bound.theta_covariance.trace();
  bound.direction_error_deg = internal::predicted_direction_error_deg(
      truth.offset, shape, bound.theta_covariance);
  return bound;
}

::testing::AssertionResult Recovers(const Calibration& truth, const Calibration& estimate,
                                    const Bound& bound, double sigmas) {
  std::string why;
  if (!estimate.Validate(&why)) {
    return ::testing::AssertionFailure()
           << "estimate is not a valid calibration: " << why;
  }
  if (!bound.ok) return ::testing::AssertionFailure() << "the bound is not finite";
  const internal::Vector9d error = theta_of(estimate) - theta_of(truth);
  const Eigen::SelfAdjointEigenSolver<internal::Matrix9d> eigen(bound.theta_covariance);
  const double largest = eigen.eigenvalues().maxCoeff();
  double worst = 0.0;
  int worst_axis = -1;
  for (int k = 0; k < 9; ++k) {
    const double variance = eigen.eigenvalues()(k);
    // Directions the model fixes have (numerically) zero variance: not free, not judged.
    if (!(variance > 1e-12 * largest)) continue;
    const double whitened =
        std::abs(eigen.eigenvectors().col(k).dot(error)) / std::sqrt(variance);
    if (whitened > worst) {
      worst = whitened;
      worst_axis = k;
    }
  }
  if (worst <= sigmas) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure()
         << "theta error is " << worst
         << " bound standard deviations along principal axis " << worst_axis << " (limit "
         << sigmas << "); error (b, M upper) = " << error.transpose()
         << ", bound sd = " << bound.theta_covariance.diagonal().cwiseSqrt().transpose();
}

void ExpectRecovers(const Calibration& truth, const Calibration& estimate,
                    const Bound& bound, double sigmas) {
  EXPECT_TRUE(Recovers(truth, estimate, bound, sigmas));
}

void MseRatio::add(const Eigen::Ref<const Eigen::VectorXd>& error,
                   const Eigen::Ref<const Eigen::MatrixXd>& covariance) {
  squared_error += error.squaredNorm();
  bound += covariance.trace();
  bound_variance += 2.0 * (covariance * covariance).trace();
}

void AccuracyTally::add(const Calibration& truth, const Calibration& estimate,
                        const Bound& bound, double predicted_deg) {
  ++trials_;
  const internal::Vector9d theta_error = theta_of(estimate) - theta_of(truth);
  const double direction_deg = internal::direction_error_deg(truth, estimate);
  if (!theta_error.allFinite() || !std::isfinite(direction_deg) || !bound.ok ||
      !estimate.soft_iron.allFinite() || !estimate.offset.allFinite()) {
    ++non_finite_;
    return;
  }
  theta_.add(theta_error, bound.theta_covariance);
  // The truth in the bound's convention for W.
  const Calibration reference = internal::calibration_from(
      truth.offset, internal::shape_of(truth), bound.field_given, truth.field_strength);
  offset_.add(estimate.offset - reference.offset,
              bound.calibration_covariance.topLeftCorner<3, 3>());
  soft_iron_.add(internal::upper_triangle(estimate.soft_iron) -
                     internal::upper_triangle(reference.soft_iron),
                 bound.calibration_covariance.bottomRightCorner<6, 6>());
  // Var(e^T Q e) = 2 tr((Q Sigma)^2) for e ~ N(0, Sigma): the scalar analogue.
  const internal::Matrix9d q_sigma = bound.direction_form * bound.theta_covariance;
  const double direction_rad = direction_deg * kRadiansPerDegree;
  direction_.squared_error += direction_rad * direction_rad;
  direction_.bound += q_sigma.trace();
  direction_.bound_variance += 2.0 * (q_sigma * q_sigma).trace();
  if (predicted_deg >= 0.0 && std::isfinite(predicted_deg)) {
    ++predictions_;
    squared_predicted_ += predicted_deg * predicted_deg;
  }
}

double AccuracyTally::rms_direction_error_deg() const {
  const int finite = trials_ - non_finite_;
  return finite > 0 ? std::sqrt(direction_.squared_error / finite) / kRadiansPerDegree
                    : 0.0;
}

double AccuracyTally::rms_bound_direction_error_deg() const {
  const int finite = trials_ - non_finite_;
  return finite > 0 ? std::sqrt(direction_.bound / finite) / kRadiansPerDegree : 0.0;
}

double AccuracyTally::rms_predicted_deg() const {
  return predictions_ > 0 ? std::sqrt(squared_predicted_ / predictions_) : 0.0;
}

std::string AccuracyTally::Describe() const {
  std::ostringstream text;
  const auto group = [&text](const char* name, const MseRatio& ratio) {
    text << name << " ";
    if (ratio.applies()) {
      text << ratio.ratio() << " x (sd " << ratio.ratio_sd() << ")";
    } else {
      text << "fixed by the model";
    }
  };
  text << trials_ << " trials (" << non_finite_
       << " non-finite); mean squared error / CRLB: ";
  group("offset", offset_);
  text << ", ";
  group("soft iron", soft_iron_);
  text << ", ";
  group("theta", theta_);
  text << "; RMS direction error " << rms_direction_error_deg()
       << " deg = " << direction_ratio() << " x the bound's "
       << rms_bound_direction_error_deg() << " deg (sd " << direction_ratio_sd() << ")";
  if (predictions_ > 0) text << "; RMS predicted " << rms_predicted_deg() << " deg";
  return text.str();
}

::testing::AssertionResult WithinBound(const AccuracyTally& tally, double factor) {
  if (tally.trials() == 0) return ::testing::AssertionFailure() << "no trials";
  const bool soft_iron_ok =
      !tally.soft_iron().applies() || tally.soft_iron().ratio() <= factor;
  if (tally.non_finite() > 0 || !(tally.offset().ratio() <= factor) || !soft_iron_ok ||
      !(tally.direction_ratio() <= factor)) {
    return ::testing::AssertionFailure() << tally.Describe() << "; limit " << factor;
  }
  return ::testing::AssertionSuccess() << tally.Describe();
}

::testing::AssertionResult PredictionMatches(const AccuracyTally& tally, double factor) {
  const double predicted = tally.rms_predicted_deg();
  const double observed = tally.rms_direction_error_deg();
  if (!(predicted > 0.0) || !(observed > 0.0)) {
    return ::testing::AssertionFailure()
           << "need positive predicted and observed errors: " << tally.Describe();
  }
  const double ratio = observed / predicted;
  if (ratio <= factor && ratio >= 1.0 / factor) {
    return ::testing::AssertionSuccess() << "observed / predicted = " << ratio;
  }
  return ::testing::AssertionFailure()
         << "observed / predicted = " << ratio << " outside [1/" << factor << ", "
         << factor << "]: " << tally.Describe();
}

}  // namespace magcal::test_support
