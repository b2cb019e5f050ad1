#include "refine.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <random>
#include <string>

#include "algebraic_fit.h"
#include "magcal/simulate.h"

namespace magcal::internal {
namespace {

constexpr std::uint32_t kSeed = 424242;
Simulation simulate_scenario(Trajectory trajectory, std::int64_t samples,
                             std::uint64_t seed, double outlier_fraction = 0.0) {
  SimulationOptions options;
  options.truth = thesis_truth();
  options.trajectory = trajectory;
  options.samples = samples;
  options.quantisation = 0.0;
  options.outlier_fraction = outlier_fraction;
  options.seed = seed;
  return simulate(options);
}

Ellipsoid truth_ellipsoid(const Calibration& truth) {
  Ellipsoid e;
  e.centre = truth.offset;
  e.shape = truth.field_strength * truth.soft_iron.inverse();
  return e;
}

// Both forms minimise the same objective: from the same start they reach the same
// estimate, to far below its standard deviation (sigma / sqrt(N) ~ 0.02 uT here).
TEST(Refine, ProjectionAndLatentFormsAgree) {
  for (Model model : {Model::kSphere, Model::kDiagonal, Model::kSymmetric}) {
    for (Loss loss : {Loss::kNone, Loss::kHuber}) {
      const Simulation simulation =
          simulate_scenario(Trajectory::kUpperHemisphere, 300, kSeed + 2, 0.02);
      const AlgebraicFit start = algebraic_fit(simulation.raw, model);
      ASSERT_EQ(start.status, FitStatus::kOk) << start.message;
      RefineOptions options;
      options.model = model;
      options.loss = loss;
      options.loss_scale = 0.6;  // 2 sigma
      options.function_tolerance = 1e-15;
      // One thread: a relative cost change of 1e-15 is at the round-off of the cost's sum
      // (3e-12 of 3200), and with more threads Ceres sums the cost and the Schur
      // complement in an order that changes from run to run. The latent form converges
      // linearly (Gauss-Newton drops the curvature of its unit-sphere directions), so
      // where a stop lands decides many iterations: 83 every run for diagonal/none with
      // one thread, 83 to 105 with two, past max_iterations (100) in about 5 % of runs.
      options.num_threads = 1;
      const RefineResult projection =
          refine(simulation.raw, {start.centre, start.shape}, options);
      const RefineResult latent =
          refine_latent(simulation.raw, {start.centre, start.shape}, options);
      ASSERT_TRUE(projection.success) << projection.message;
      ASSERT_TRUE(latent.success) << latent.message;
      const std::string label = std::string(to_string(model)) + "/" + to_string(loss);
      // Run both to a relative cost change of 1e-15 so that the comparison is between
      // optima, not stopping rules: that leaves each about sqrt(1e-15 C) / sigma ~ 1e-5
      // standard deviations away (cost C ~ 3400 with the outliers). Require agreement
      // within 1 % of sigma / sqrt(N) (the offset's sd): 1.7e-4 uT.
      const double agreement = 0.01 * 0.3 / std::sqrt(300.0);
      EXPECT_LT((projection.ellipsoid.centre - latent.ellipsoid.centre).norm(), agreement)
          << label;
      EXPECT_LT((projection.ellipsoid.shape - latent.ellipsoid.shape).norm(), agreement)
          << label;
      EXPECT_NEAR(projection.final_cost, latent.final_cost, 1e-9 * latent.final_cost)
          << label;
    }
  }
}

TEST(Refine, ReducesTheErrorOfTheAlgebraicFitOnAHemisphere) {
  // The algebraic fit's bias grows on partial coverage; the ML refinement removes it.
  // Averaged over trials so that the comparison is between errors, not draws.
  constexpr int kTrials = 10;
  double algebraic_error = 0.0, refined_error = 0.0;
  for (int trial = 0; trial < kTrials; ++trial) {
    SimulationOptions options;
    options.truth = thesis_truth();
    options.trajectory = Trajectory::kUpperHemisphere;
    options.samples = 2000;
    options.noise_sigma = 1.0;  // 2 % of the field: makes the bias visible
    options.seed = kSeed + 10 + trial;
    const Simulation simulation = simulate(options);
    const Ellipsoid truth = truth_ellipsoid(simulation.truth);
    const AlgebraicFit start = algebraic_fit(simulation.raw, Model::kSymmetric);
    ASSERT_EQ(start.status, FitStatus::kOk);
    const RefineResult refined = refine(simulation.raw, {start.centre, start.shape}, {});
    ASSERT_TRUE(refined.success) << refined.message;
    algebraic_error += (start.centre - truth.centre).squaredNorm();
    refined_error += (refined.ellipsoid.centre - truth.centre).squaredNorm();
  }
  EXPECT_LT(refined_error, 0.5 * algebraic_error);
}

TEST(Refine, HuberResistsOutlierBursts) {
  const Simulation simulation =
      simulate_scenario(Trajectory::kTumble, 3000, kSeed + 3, 0.02);
  const Ellipsoid truth = truth_ellipsoid(simulation.truth);
  const AlgebraicFit start = algebraic_fit(simulation.raw, Model::kSymmetric);
  ASSERT_EQ(start.status, FitStatus::kOk);
  RefineOptions plain, huber;
  huber.loss = Loss::kHuber;
  huber.loss_scale = 0.6;
  const RefineResult plain_fit =
      refine(simulation.raw, {start.centre, start.shape}, plain);
  const RefineResult huber_fit =
      refine(simulation.raw, {start.centre, start.shape}, huber);
  ASSERT_TRUE(plain_fit.success && huber_fit.success);
  const double plain_error = (plain_fit.ellipsoid.centre - truth.centre).norm();
  const double huber_error = (huber_fit.ellipsoid.centre - truth.centre).norm();
  // Offset sd without outliers ~ sigma sqrt(3 / N) = 0.01 uT; Huber bounds each outlier's
  // pull by scale / distance. It must do several times better than plain least squares.
  EXPECT_LT(huber_error, 0.25 * plain_error)
      << "plain " << plain_error << " huber " << huber_error;
}

TEST(Refine, RejectsBadInput) {
  RefineOptions options;
  options.model = Model::kAuto;
  const Eigen::Matrix3Xd raw = Eigen::Matrix3Xd::Random(3, 20);
  EXPECT_FALSE(refine(raw, {}, options).success);
  options.model = Model::kSymmetric;
  options.loss = Loss::kCauchy;
  options.loss_scale = 0.0;
  EXPECT_FALSE(refine(raw, {}, options).success);
  Ellipsoid bad;
  bad.shape = -Eigen::Matrix3d::Identity();
  EXPECT_FALSE(refine(raw, bad, RefineOptions()).success);
}

}  // namespace
}  // namespace magcal::internal
