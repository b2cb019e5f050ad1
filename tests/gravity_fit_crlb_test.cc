// The joint (gravity) fit against its Cramer-Rao bound: a Monte Carlo, slow (labelled).
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstdio>

#include "gravity_fit.h"
#include "gravity_fit_scenarios.h"

namespace magcal::internal {
namespace {

using namespace gravity_test;  // NOLINT: the suite's scenarios

// Mean over a Monte Carlo of poses at rest (white noise exactly as modelled, the noise
// given, no quantisation) of the joint error's normalised squared size e^T Sigma^-1 e
// divided by the parameter count (13): 1 for an efficient estimator whose covariance is
// the bound. Sigma is the fit's own covariance.
double mean_normalised_error(Trajectory trajectory, int trials) {
  double sum = 0.0;
  for (int trial = 0; trial < trials; ++trial) {
    Scenario scenario;
    scenario.trajectory = trajectory;
    scenario.quantisation = 0.0;
    scenario.seed = 1000 + static_cast<std::uint64_t>(trial);
    const Simulation sim = simulate_scenario(scenario);
    GravityFitOptions options;
    // The simulator's noise: poses at rest are independent draws, so the second
    // differences cannot estimate it.
    options.mag_noise_sigma = 0.3;
    options.accel_noise_mps2 = 0.03;
    const GravityFitResult fit =
        joint_fit(sim, magnitude_only(sim.raw).ellipsoid, options);
    EXPECT_TRUE(fit.ok()) << fit.message;  // the consistency check holds too
    if (fit.covariance.size() == 0) return std::nan("");
    const Eigen::VectorXd e = parameter_error(sim, fit, 60.0);
    sum += e.dot(fit.covariance.ldlt().solve(e));
  }
  const double ratio = sum / trials / 13.0;
  std::printf("%s: mean normalised squared error / 13 = %.3f over %d trials\n",
              to_string(trajectory), ratio, trials);
  return ratio;
}

// Issue 13: the joint MSE within 1.15x of the bound. 40 trials: the mean of
// chi-square(13) / 13 over 40 has a spread of 0.062, so 1.15 is 2.4 spreads above 1.
constexpr int kTrials = 40;
constexpr double kTolerance = 1.15;

// Over the sphere (kTumble): 1.10 over these 40 trials before the dip's second-order
// term (1.17 over 200, dip z +1.34), now 1.02 (1.03 over 200).
TEST(GravityFitBound, JointErrorAtTheCramerRaoBoundOverTheSphere) {
  EXPECT_LE(mean_normalised_error(Trajectory::kTumble, kTrials), kTolerance);
}

// Level-only poses (yaw all round, tilt within 25 deg). Before the dip residual's
// second-order term (gravity_fit.h, "the dip's second order") the mean was 1.25 over
// these 40 trials (1.16 over 200), with the dip biased by +0.8 of its standard deviation
// (+0.66 over 200); now 1.04 (0.99 over 200, every parameter's mean z within 0.2).
TEST(GravityFitBound, JointErrorAtTheCramerRaoBoundLevelOnly) {
  EXPECT_LE(mean_normalised_error(Trajectory::kYawOnly, kTrials), kTolerance);
}

}  // namespace
}  // namespace magcal::internal
