// Every way a fit can fail numerically ends in a status with a reason, never in a
// calibration or a NaN (issue 7, "no silent numerical failure"). Each test forces one
// path: through fit() where data can reach it, and through the internal stage otherwise
// (the stage's guard is what fit() relies on).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "algebraic_fit.h"
#include "magcal/fit.h"
#include "magcal/simulate.h"
#include "refine.h"
#include "uncertainty.h"

namespace magcal {
namespace {

using ::testing::HasSubstr;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

// The thesis-sized simulation (14,326 samples, uT, rotated soft iron).
const Simulation& thesis() {
  static const Simulation simulation = [] {
    SimulationOptions options;
    options.truth = thesis_truth();
    return simulate(options);
  }();
  return simulation;
}

// Every number a summary reports is finite, whatever its status.
void ExpectAllFinite(const FitSummary& s) {
  EXPECT_TRUE(std::isfinite(s.rms_before) && std::isfinite(s.rms_before_percent));
  EXPECT_TRUE(std::isfinite(s.rms_after) && std::isfinite(s.rms_after_percent));
  EXPECT_TRUE(std::isfinite(s.noise_sigma) && std::isfinite(s.loss_scale));
  EXPECT_TRUE(std::isfinite(s.predicted_heading_error_deg));
  EXPECT_TRUE(s.covariance.allFinite());
  EXPECT_TRUE(s.calibration.offset.allFinite() && s.calibration.soft_iron.allFinite());
  EXPECT_TRUE(std::isfinite(s.calibration.field_strength));
  EXPECT_TRUE(std::isfinite(s.coverage.fraction));
}

// A refusal: the expected status, a reason containing `reason`, finite numbers.
void ExpectRefused(const FitSummary& s, FitStatus status, const std::string& reason) {
  EXPECT_FALSE(s.ok());
  EXPECT_EQ(s.status, status) << to_string(s.status) << ": " << s.message;
  EXPECT_THAT(s.message, HasSubstr(reason));
  ExpectAllFinite(s);
}

TEST(FitFailure, NonFiniteSampleIsNamed) {
  for (double bad : {kNaN, kInf, -kInf}) {
    Eigen::Matrix3Xd raw = thesis().raw;
    raw(2, 4321) = bad;
    const FitSummary s = fit(raw, FitOptions());
    ExpectRefused(s, FitStatus::kDegenerate, "sample 4321 has a non-finite value");
    EXPECT_EQ(s.offending_sample, 4321);
  }
}

TEST(FitFailure, OneHugeSampleIsNamedBeforeItCanOverflow) {
  // 1e300 squared is inf: without the screen the scatter, the algebraic fit and the
  // refinement's cost would all overflow.
  for (double huge : {1e300, -1e300, 1e30}) {
    Eigen::Matrix3Xd raw = thesis().raw;
    raw(0, 99) = huge;
    const FitSummary s = fit(raw, FitOptions());
    ExpectRefused(s, FitStatus::kDegenerate, "sample 99 has magnitude");
    EXPECT_THAT(s.message, HasSubstr("not a field reading"));
    EXPECT_EQ(s.offending_sample, 99);
  }
}

TEST(FitFailure, SamplesInNoUnitAreRefused) {
  // 1e+-150: squares under- or overflow in double; 1e+-30: beyond any unit.
  for (double scale : {1e-300, 1e-150, 1e-30, 1e30, 1e150, 1e300}) {
    const FitSummary s = fit(thesis().raw * scale, FitOptions());
    ExpectRefused(s, FitStatus::kDegenerate, "typical sample magnitude");
    EXPECT_EQ(s.offending_sample, -1);
  }
  // Every real unit fits: tesla (1e-6 of uT) to nanotesla (1e3).
  for (double scale : {1e-6, 1e3}) {
    const FitSummary s = fit(thesis().raw * scale, FitOptions());
    EXPECT_TRUE(s.ok()) << scale << ": " << s.message;
  }
}

TEST(FitFailure, MostlyZeroSamplesSayTheSensorWasNotRead) {
  Eigen::Matrix3Xd raw = thesis().raw;
  raw.leftCols(raw.cols() / 2 + 1).setZero();
  ExpectRefused(fit(raw, FitOptions()), FitStatus::kDegenerate,
                "more than half of the samples are (0, 0, 0)");
}

TEST(FitFailure, RankDeficientAlgebraicSolve) {
  // The six ends of the axes, repeated: not coplanar, but six points do not determine
  // the nine coefficients of a symmetric quadric (the normal equations are singular).
  Eigen::Matrix3Xd raw(3, 60);
  for (int i = 0; i < raw.cols(); ++i) {
    Eigen::Vector3d end = Eigen::Vector3d::Zero();
    end(i % 3) = (i / 3) % 2 == 0 ? 50.0 : -50.0;
    raw.col(i) = end + Eigen::Vector3d(1, 2, 3);
  }
  ExpectRefused(fit(raw, FitOptions()), FitStatus::kDegenerate, "rank-deficient");
}

TEST(FitFailure, QuadricThatIsNotAnEllipsoid) {
  // The one-sheet hyperboloid x^2 + y^2 - z^2 = 50^2.
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> angle(0.0, 2.0 * M_PI), height(-50.0, 50.0);
  Eigen::Matrix3Xd raw(3, 2000);
  for (int i = 0; i < raw.cols(); ++i) {
    const double z = height(rng), a = angle(rng), r = std::sqrt(2500.0 + z * z);
    raw.col(i) << r * std::cos(a), r * std::sin(a), z;
  }
  ExpectRefused(fit(raw, FitOptions()), FitStatus::kNotEllipsoid, "not an ellipsoid");
}

TEST(FitFailure, ASmallPatchOfDirectionsSaysHowToTurn) {
  // The field direction within a 10-degree cap (a short pan): whichever stage fails, the
  // message starts from the rotation the log lacks. The patch's robust centre lies inside
  // the patch, where the directions seem to spread all round; about the algebraic
  // sphere's centre they barely change.
  SimulationOptions options;
  options.truth = thesis_truth();
  options.trajectory = Trajectory::kCap;
  options.cap_half_angle_deg = 10.0;
  options.samples = 2000;
  const FitSummary summary = fit(simulate(options).raw, FitOptions());
  EXPECT_FALSE(summary.ok());
  EXPECT_THAT(summary.message,
              HasSubstr("the field direction barely changed: rotate about"));
  ExpectAllFinite(summary);
}

TEST(FitFailure, IterationCapIsNotAConvergedFit) {
  // The thesis data take two Levenberg-Marquardt iterations from the algebraic start;
  // stopped after one, the estimate is not the maximum-likelihood one.
  FitOptions options;
  options.max_iterations = 1;
  for (Model model : {Model::kSymmetric, Model::kAuto}) {
    options.model = model;
    ExpectRefused(fit(thesis().raw, options), FitStatus::kNoConvergence,
                  "did not converge within 1 iteration");
  }
  options.max_iterations = 100;
  EXPECT_TRUE(fit(thesis().raw, options).ok());
}

TEST(FitFailure, SingularInformationIsIllConditioned) {
  // No real data set has a reciprocal condition above 0.999 (that needs parameters
  // uncorrelated to 1e-3): forces the guard on the covariance's inverse.
  FitOptions options;
  options.min_reciprocal_condition = 0.999;
  const FitSummary s = fit(thesis().raw, options);
  ExpectRefused(s, FitStatus::kIllConditioned, "cannot pin down");
  EXPECT_TRUE(s.covariance.isZero());  // no covariance from a singular inverse
}

TEST(FitFailure, OptionsThatWouldOverflow) {
  for (double field : {1e-300, 1e300, kInf, kNaN, 0.0, -48.0}) {
    FitOptions options;
    options.field_strength = field;
    ExpectRefused(fit(thesis().raw, options), FitStatus::kInvalidOptions,
                  "field_strength");
  }
  FitOptions options;
  options.loss_scale = kNaN;
  ExpectRefused(fit(thesis().raw, options), FitStatus::kInvalidOptions, "loss_scale");
}

// The stages' own guards, forced with inputs fit() screens out before they get there.

TEST(FitFailureStages, RefineRefusesAnInvalidStart) {
  internal::RefineOptions options;
  for (double bad : {kNaN, 0.0, -1.0}) {
    internal::Ellipsoid start;
    start.shape = 48.0 * Eigen::Matrix3d::Identity();
    start.shape(1, 1) = bad;
    const internal::RefineResult r = internal::refine(thesis().raw, start, options);
    EXPECT_FALSE(r.success);
    EXPECT_THAT(r.message, HasSubstr("starting ellipsoid is not valid"));
  }
}

TEST(FitFailureStages, RefineReportsAnEvaluationThatOverflows) {
  // A sample at 1e300: its squared distance is inf, the cost function refuses every
  // evaluation and Ceres fails; refine() says so instead of returning parameters.
  Eigen::Matrix3Xd raw = thesis().raw;
  raw(0, 7) = 1e300;
  internal::Ellipsoid start;
  start.centre = thesis().truth.offset;
  start.shape = internal::shape_of(thesis().truth);
  const internal::RefineResult r = internal::refine(raw, start, {});
  EXPECT_FALSE(r.success);
  EXPECT_THAT(r.message, HasSubstr("the refinement failed"));
}

TEST(FitFailureStages, ProjectionRefusesAShapeThatIsNotPositiveDefinite) {
  internal::Ellipsoid ellipsoid;
  ellipsoid.shape = Eigen::Vector3d(48.0, 48.0, -1.0).asDiagonal();
  Eigen::VectorXd distances;
  EXPECT_FALSE(internal::project_all(thesis().raw, ellipsoid, &distances, nullptr));
  ellipsoid.shape(2, 2) = 48.0;
  ellipsoid.centre.x() = kNaN;
  EXPECT_FALSE(internal::project_all(thesis().raw, ellipsoid, &distances, nullptr));
}

TEST(FitFailureStages, CovarianceRefusesSingularOrNonFiniteInformation) {
  const Eigen::MatrixXd basis = Eigen::MatrixXd::Identity(9, 9);
  internal::Matrix9d covariance = internal::Matrix9d::Constant(42.0);
  double reciprocal_condition = -1.0;
  // All information in one direction: rank 1.
  internal::Vector9d direction = internal::Vector9d::Ones();
  const internal::Matrix9d rank_one = direction * direction.transpose();
  EXPECT_FALSE(internal::theta_covariance(rank_one, basis, 0.3, 1e-10, &covariance,
                                          &reciprocal_condition));
  EXPECT_LT(reciprocal_condition, 1e-10);
  internal::Matrix9d nan_information = internal::Matrix9d::Identity();
  nan_information(3, 4) = nan_information(4, 3) = kNaN;
  EXPECT_FALSE(internal::theta_covariance(nan_information, basis, 0.3, 1e-10, &covariance,
                                          &reciprocal_condition));
  EXPECT_EQ(reciprocal_condition, 0.0);
  EXPECT_FALSE(internal::theta_covariance(internal::Matrix9d::Identity(), basis, kInf,
                                          1e-10, &covariance, &reciprocal_condition));
  EXPECT_TRUE((covariance.array() == 42.0).all());  // untouched on failure
}

TEST(FitFailure, GrossReadingsDoNotBreakTheAlgebraicStart) {
  // 200 HMC5883L-style overflow markers (-4096 on every axis, 21 radii away) among
  // 14,326 samples in counts: the algebraic fit on everything misses the ellipsoid (its
  // median distance is 16 % of the radius); the start retried without them succeeds,
  // and the refinement flags them as outliers.
  Eigen::Matrix3Xd raw = thesis().raw / 0.15;
  std::vector<std::int64_t> markers;
  for (int i = 0; i < 200; ++i) {
    raw.col(50 * i).setConstant(-4096.0);
    markers.push_back(50 * i);
  }
  const FitSummary s = fit(raw, FitOptions());
  ASSERT_TRUE(s.ok()) << s.message;
  EXPECT_EQ(s.outlier_indices, markers);
  Calibration truth = thesis().truth;
  truth.offset /= 0.15;
  truth.soft_iron *= 0.15;
  // Within 3 x the predicted error (for a chi-like error with mean square equal to the
  // prediction's, a 3x excess has probability under 0.3 % even with one degree of
  // freedom).
  EXPECT_LT(internal::direction_error_deg(truth, s.calibration),
            3.0 * s.predicted_heading_error_deg);
}

// Saturation: the field beyond the sensor's range reads as the range's limit.

// The thesis data with axis x clipped at `fraction` of its maximum; returns the count.
int clip_x(double fraction, Eigen::Matrix3Xd* raw) {
  const double limit = fraction * raw->row(0).maxCoeff();
  int clipped = 0;
  for (Eigen::Index i = 0; i < raw->cols(); ++i) {
    if ((*raw)(0, i) >= limit) {
      (*raw)(0, i) = limit;
      ++clipped;
    }
  }
  return clipped;
}

TEST(FitSaturation, ClippedReadingsAreLeftOutAndReported) {
  // Clipping x at half its maximum flattens 17 % of the samples onto a plane. Kept in,
  // they bias the fit by about 1 degree of heading while the prediction still says
  // 0.02 (measured before this check existed); left out, the error is back at the
  // bound of what remains.
  Eigen::Matrix3Xd raw = thesis().raw;
  const int clipped = clip_x(0.5, &raw);
  ASSERT_GT(clipped, 2000);
  const FitSummary s = fit(raw, FitOptions());
  ASSERT_TRUE(s.ok()) << s.message;
  EXPECT_EQ(static_cast<int>(s.saturated_indices.size()), clipped);
  EXPECT_EQ(s.samples_used, raw.cols() - clipped);
  EXPECT_THAT(s.saturation, HasSubstr("x at "));
  EXPECT_THAT(s.message, HasSubstr("saturated readings"));
  for (std::int64_t index : s.saturated_indices) {
    ASSERT_EQ(raw(0, index), raw.row(0).maxCoeff());
  }
  // Within 3 x the predicted error (for a chi-like error with mean square equal to the
  // prediction's, a 3x excess has probability under 0.3 % even with one degree of
  // freedom).
  const double error = internal::direction_error_deg(thesis().truth, s.calibration);
  EXPECT_LT(error, 3.0 * s.predicted_heading_error_deg)
      << "predicted " << s.predicted_heading_error_deg;
}

TEST(FitSaturation, UnclippedExtremesAreNotSaturation) {
  // Quantised data share values at each axis's extremes too (AK8963: 0.15 uT steps);
  // those readings lie on the ellipsoid, not inside it.
  SimulationOptions options;
  options.truth = thesis_truth();
  options.quantisation = 1.5;  // coarse: many samples share each extreme value
  const Simulation coarse = simulate(options);
  const FitSummary s = fit(coarse.raw, FitOptions());
  ASSERT_TRUE(s.ok()) << s.message;
  EXPECT_TRUE(s.saturated_indices.empty()) << s.saturation;
}

}  // namespace
}  // namespace magcal
