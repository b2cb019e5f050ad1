#include "heading_error.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>

#include "magcal/fit.h"
#include "residual_structure.h"
#include "ellipsoid.h"
#include "uncertainty.h"

namespace magcal::internal {
namespace {

constexpr double kPi = 3.14159265358979323846;

// The compass heading of direction `h` about vertical `up`, measured from `reference`.
double heading(const Eigen::Vector3d& h, const Eigen::Vector3d& up,
               const Eigen::Vector3d& reference) {
  const Eigen::Vector3d horizontal = h - h.dot(up) * up;
  const Eigen::Vector3d north = (reference - reference.dot(up) * up).normalized();
  return std::atan2(north.cross(horizontal).dot(up), north.dot(horizontal));
}

// heading_variance() is the first-order variance of the heading of u + e, e ~ N(0, C)
// perpendicular to u. 20000 draws: the sample variance's relative standard error is
// sqrt(2 / 20000) = 1 %, so 5 % holds at 5 standard errors.
TEST(HeadingVariance, MatchesMonteCarloOfDirectionErrors) {
  std::mt19937_64 random(11);
  std::normal_distribution<double> normal;
  const Eigen::Vector3d up = Eigen::Vector3d(0.1, -0.2, 1.0).normalized();
  for (double dip_deg : {10.0, 45.0, 70.0}) {
    const double dip = dip_deg * kPi / 180.0;
    const Eigen::Vector3d east = up.unitOrthogonal();
    const Eigen::Vector3d u = (std::cos(dip) * east - std::sin(dip) * up).normalized();
    // A small anisotropic covariance in the tangent plane.
    const Eigen::Vector3d t1 = u.unitOrthogonal(), t2 = u.cross(t1);
    const Eigen::Matrix3d c = 1e-6 * (t1 * t1.transpose() * 2.0 + t2 * t2.transpose() +
                                      0.5 * (t1 * t2.transpose() + t2 * t1.transpose()));
    const Eigen::LLT<Eigen::Matrix3d> root(c + 1e-18 * Eigen::Matrix3d::Identity());
    double sum = 0.0;
    const int draws = 20000;
    for (int k = 0; k < draws; ++k) {
      const Eigen::Vector3d e =
          root.matrixL() *
          Eigen::Vector3d(normal(random), normal(random), normal(random));
      const double change =
          std::remainder(heading(u + e, up, u) - heading(u, up, u), 2 * kPi);
      sum += change * change;
    }
    EXPECT_NEAR(sum / draws / heading_variance(u, up, c), 1.0, 0.05) << dip_deg;
  }
}

// The absorbed-structure covariance is what an ellipsoid fit really does with a radial
// error of degree 1 and 2: fit noise-free samples of a sphere whose radius is perturbed
// by random degree-1/2 harmonics, and compare the mean squared direction error of the
// fitted calibration with the direction error absorbed_theta_covariance() predicts. 300 draws: the
// mean square's relative standard error is about sqrt(2 / 300) / sqrt(8 / 3) = 5 %
// averaged over directions; 20 % is 4 of them.
TEST(AbsorbedStructure, MatchesWhatTheFitAbsorbs) {
  std::mt19937_64 random(5);
  const double per_coefficient = 1e-4;  // 1 % relative radial error per coefficient
  std::normal_distribution<double> coefficient(0.0, std::sqrt(per_coefficient));
  const Eigen::Matrix3Xd u = fibonacci_sphere(1500);
  const Eigen::Matrix3Xd probes = fibonacci_sphere(60);
  // The degree-2 harmonics in Cartesian form, normalised as residual_structure.cc does.
  auto degree_two = [](const Eigen::Vector3d& v, int k) {
    const double x = v.x(), y = v.y(), z = v.z();
    const double forms[5] = {x * x - y * y, x * x + y * y - 2 * z * z, 2 * x * y,
                             2 * x * z, 2 * y * z};
    const double norms[5] = {std::sqrt(7.5 / 2.0), std::sqrt(7.5 / 6.0),
                             std::sqrt(7.5 / 2.0), std::sqrt(7.5 / 2.0),
                             std::sqrt(7.5 / 2.0)};
    return forms[k] * norms[k];
  };
  FitOptions options;
  options.loss = Loss::kNone;
  options.weighting = Weighting::kTime;
  // A soft-iron shape, so that the symmetric convention's rotation is exercised too.
  const Eigen::Matrix3d shape =
      Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix() *
      Eigen::Vector3d(56.0, 50.0, 43.0).asDiagonal() *
      Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix().transpose();
  const Eigen::Matrix3d shape_inverse = shape.inverse();
  const Matrix9d absorbed = absorbed_theta_covariance(shape, per_coefficient);
  double measured = 0.0, predicted = 0.0;
  const int draws = 300;
  for (int d = 0; d < draws; ++d) {
    double c[8];
    for (double& value : c) value = coefficient(random);
    Eigen::Matrix3Xd raw(3, u.cols());
    for (Eigen::Index i = 0; i < u.cols(); ++i) {
      const Eigen::Vector3d v = u.col(i);
      double s = std::sqrt(3.0) * (c[0] * v.x() + c[1] * v.y() + c[2] * v.z());
      for (int k = 0; k < 5; ++k) s += c[3 + k] * degree_two(v, k);
      raw.col(i) = shape * ((1.0 + s) * v) + Eigen::Vector3d(10, -5, 20);
    }
    const FitSummary summary = fit(raw, options);
    ASSERT_TRUE(summary.calibration.Validate(nullptr)) << summary.message;
    for (Eigen::Index p = 0; p < probes.cols(); ++p) {
      const Eigen::Vector3d m = Eigen::Vector3d(10, -5, 20) + shape * probes.col(p);
      const Eigen::Vector3d h = summary.calibration.apply(m).normalized();
      measured += (h - probes.col(p)).squaredNorm();  // small angles: |e|^2
      predicted += direction_error_covariance(shape_inverse, absorbed, probes.col(p)).trace();
    }
  }
  EXPECT_NEAR(measured / predicted, 1.0, 0.2);
}

HeadingErrorInputs sphere_inputs(const Eigen::Matrix3Xd* directions, double dip) {
  HeadingErrorInputs inputs;
  inputs.ellipsoid.centre = Eigen::Vector3d(3, 1, -2);
  inputs.ellipsoid.shape = Eigen::Vector3d(48, 50, 44).asDiagonal();
  inputs.covariance = 0.04 * Matrix9d::Identity();
  inputs.directions = directions;
  inputs.context.inclination_rad = dip;
  return inputs;
}

// Over the sphere with an unknown vertical, the heading error is the 3-D direction error
// of predicted_direction_error_deg() times 1 / (sqrt(2) cos(inclination)).
TEST(PredictHeadingError, SphereFigureIsTheDirectionErrorScaledByInclination) {
  const Eigen::Matrix3Xd directions = fibonacci_sphere(500);
  for (double dip_deg : {0.0, 60.0}) {
    const double dip = dip_deg * kPi / 180.0;
    const HeadingErrorInputs inputs = sphere_inputs(&directions, dip);
    const HeadingErrorPrediction p = predict_heading_error(inputs);
    const double direction = predicted_direction_error_deg(
        inputs.ellipsoid.centre, inputs.ellipsoid.shape, inputs.covariance);
    EXPECT_NEAR(p.sphere_deg, direction / (std::sqrt(2.0) * std::cos(dip)),
                1e-9 * direction);
    EXPECT_EQ(p.envelope, UseEnvelope::kSphere);
    EXPECT_EQ(p.use_deg, p.sphere_deg);
  }
}

// A known vertical: the attitudes of use are every heading at each visited tilt, so a log
// that visits one heading predicts what a full turn at that tilt would.
TEST(PredictHeadingError, KnownVerticalTurnsThroughEveryHeading) {
  const double dip = 60.0 * kPi / 180.0;
  const Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  Eigen::Matrix3Xd ring(3, 360), one_heading(3, 360), verticals(3, 360);
  for (int i = 0; i < 360; ++i) {
    const double a = 2 * kPi * i / 360;
    ring.col(i) << std::cos(dip) * std::cos(a), std::cos(dip) * std::sin(a),
        -std::sin(dip);
    one_heading.col(i) << std::cos(dip), 0.0, -std::sin(dip);
    verticals.col(i) = up;
  }
  HeadingErrorInputs full = sphere_inputs(&ring, dip);
  full.context.verticals = &verticals;
  HeadingErrorInputs narrow = sphere_inputs(&one_heading, dip);
  narrow.context.verticals = &verticals;
  const HeadingErrorPrediction a = predict_heading_error(full);
  const HeadingErrorPrediction b = predict_heading_error(narrow);
  EXPECT_EQ(a.envelope, UseEnvelope::kVertical);
  EXPECT_NEAR(a.use_deg, a.visited_deg, 1e-3 * a.visited_deg);
  EXPECT_NEAR(b.use_deg, a.use_deg, 1e-3 * a.use_deg);
  EXPECT_NE(b.visited_deg, b.use_deg);
  // The sweep axis stands in for the vertical in a log without one.
  HeadingErrorInputs sweep = sphere_inputs(&ring, dip);
  sweep.context.sweep_axis = up;
  const HeadingErrorPrediction c = predict_heading_error(sweep);
  EXPECT_EQ(c.envelope, UseEnvelope::kSweepAxis);
  EXPECT_NEAR(c.use_deg, a.use_deg, 1e-9 * a.use_deg);
}

}  // namespace
}  // namespace magcal::internal
