#include "refine.h"

#include <ceres/autodiff_cost_function.h>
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
constexpr double kField = 48.0;  // uT
constexpr int kProjectionTrials = 200;

Eigen::Vector3d random_unit(std::mt19937_64& rng) {
  std::normal_distribution<double> normal;
  return Eigen::Vector3d(normal(rng), normal(rng), normal(rng)).normalized();
}

Ellipsoid random_ellipsoid(std::mt19937_64& rng, double min_axis = 0.4,
                           double max_axis = 1.6) {
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  std::normal_distribution<double> normal;
  const Eigen::Matrix3d rotation =
      Eigen::Quaterniond(normal(rng), normal(rng), normal(rng), normal(rng))
          .normalized()
          .toRotationMatrix();
  Eigen::Vector3d axes;
  for (int k = 0; k < 3; ++k)
    axes(k) = kField * (min_axis + (max_axis - min_axis) * uniform(rng));
  Ellipsoid ellipsoid;
  ellipsoid.centre = 2.0 * kField * random_unit(rng) * uniform(rng);
  ellipsoid.shape = rotation * axes.asDiagonal() * rotation.transpose();
  return ellipsoid;
}

// The closest point lies on the surface, the offset to it is along the normal, and no
// point of a dense set of surface points is closer.
TEST(EllipsoidProjector, FindsTheClosestPoint) {
  std::mt19937_64 rng(kSeed);
  std::uniform_real_distribution<double> radial(-0.5, 0.5);
  // Dense surface set: 200 x 400 grid of directions.
  for (int trial = 0; trial < kProjectionTrials; ++trial) {
    const Ellipsoid ellipsoid = random_ellipsoid(rng);
    const EllipsoidProjector projector(ellipsoid);
    ASSERT_TRUE(projector.valid());
    const Eigen::Vector3d raw =
        ellipsoid.centre + ellipsoid.shape * random_unit(rng) * (1.0 + radial(rng));
    const ClosestPoint point = projector.project(raw);
    const Eigen::Vector3d surface = ellipsoid.centre + ellipsoid.shape * point.direction;
    EXPECT_NEAR(point.direction.norm(), 1.0, 1e-12);
    const Eigen::Vector3d offset = raw - surface;
    // |offset| = |d|, and the offset is along the normal (cross product ~ 0).
    EXPECT_NEAR(std::abs(point.signed_distance), offset.norm(), 1e-9 * kField);
    EXPECT_LT(offset.cross(point.normal).norm(), 1e-8 * kField) << "trial " << trial;
    // The normal is the gradient direction of |M^-1 (p - b)|^2.
    const Eigen::Vector3d gradient =
        (ellipsoid.shape.inverse() * ellipsoid.shape.inverse() *
         (surface - ellipsoid.centre))
            .normalized();
    EXPECT_LT((gradient - point.normal).norm(), 1e-9);
    // Sign: positive outside.
    const bool outside =
        (ellipsoid.shape.inverse() * (raw - ellipsoid.centre)).norm() > 1.0;
    EXPECT_EQ(point.signed_distance > 0.0, outside);
    // Global minimum: compare with 5000 random surface points (a local minimum on the far
    // side would lose to one of them).
    double best = std::numeric_limits<double>::infinity();
    for (int k = 0; k < 5000; ++k) {
      best = std::min(
          best, (raw - ellipsoid.centre - ellipsoid.shape * random_unit(rng)).norm());
    }
    EXPECT_LE(std::abs(point.signed_distance), best + 1e-9 * kField) << "trial " << trial;
  }
}

TEST(EllipsoidProjector, RejectsInvalidShapes) {
  Ellipsoid ellipsoid;
  ellipsoid.shape = Eigen::Vector3d(1.0, -1.0, 1.0).asDiagonal();
  EXPECT_FALSE(EllipsoidProjector(ellipsoid).valid());
  ellipsoid.shape = Eigen::Matrix3d::Identity();
  ellipsoid.shape(0, 0) = std::nan("");
  EXPECT_FALSE(EllipsoidProjector(ellipsoid).valid());
}

TEST(EllipsoidProjector, SampleAtTheCentre) {
  Ellipsoid ellipsoid;
  ellipsoid.shape = Eigen::Vector3d(3.0, 1.0, 2.0).asDiagonal();
  const ClosestPoint point =
      EllipsoidProjector(ellipsoid).project(Eigen::Vector3d::Zero());
  EXPECT_TRUE(point.direction.allFinite());
  EXPECT_NEAR(point.signed_distance, -1.0, 1e-12);  // the end of the shortest axis
}

// The parameter vector of the latent functor for autodiff: same layout as refine's.
template <int kParameters>
struct LatentForAutodiff {
  Eigen::Vector3d raw;
  template <typename T>
  bool operator()(const T* p, const T* u, T* r) const {
    Eigen::Matrix<T, 3, 3> m = Eigen::Matrix<T, 3, 3>::Zero();
    if (kParameters == 4) {
      m(0, 0) = m(1, 1) = m(2, 2) = p[3];
    } else if (kParameters == 6) {
      m(0, 0) = p[3];
      m(1, 1) = p[4];
      m(2, 2) = p[5];
    } else {
      m << p[3], p[4], p[5], p[4], p[6], p[7], p[5], p[7], p[8];
    }
    const Eigen::Matrix<T, 3, 1> uu(u[0], u[1], u[2]);
    const Eigen::Matrix<T, 3, 1> b(p[0], p[1], p[2]);
    const Eigen::Matrix<T, 3, 1> e = raw.cast<T>() - (b + m * uu);
    for (int k = 0; k < 3; ++k) r[k] = e[k];
    return true;
  }
};

// Hand-written Jacobian of the signed distance against (a) autodiff of the latent
// residual projected on the normal at the closest point (envelope theorem), and (b)
// central differences of the whole closest-point solve.
template <int kParameters>
void CheckDistanceJacobian(Model model, std::mt19937_64& rng) {
  for (int trial = 0; trial < 50; ++trial) {
    Ellipsoid ellipsoid = random_ellipsoid(rng);
    if (model != Model::kSymmetric) {
      ellipsoid.shape = Eigen::Matrix3d(ellipsoid.shape.diagonal().asDiagonal());
    }
    if (model == Model::kSphere) {
      ellipsoid.shape = kField * Eigen::Matrix3d::Identity();
    }
    Eigen::VectorXd p = to_parameters(model, ellipsoid);
    ellipsoid = from_parameters(model, p.data());
    const Eigen::Vector3d raw =
        ellipsoid.centre + ellipsoid.shape * random_unit(rng) * 1.1;
    const ClosestPoint point = EllipsoidProjector(ellipsoid).project(raw);
    Eigen::Matrix<double, 1, kParameters> hand;
    distance_jacobian(model, point, hand.data());

    ceres::AutoDiffCostFunction<LatentForAutodiff<kParameters>, 3, kParameters, 3> cost(
        new LatentForAutodiff<kParameters>{raw});
    Eigen::Vector3d u = point.direction;
    const double* parameters[2] = {p.data(), u.data()};
    Eigen::Matrix<double, 3, kParameters, Eigen::RowMajor> j_theta;
    Eigen::Matrix<double, 3, 3, Eigen::RowMajor> j_u;
    double* jacobians[2] = {j_theta.data(), j_u.data()};
    double residual[3];
    ASSERT_TRUE(cost.Evaluate(parameters, residual, jacobians));
    const Eigen::Matrix<double, 1, kParameters> autodiff =
        point.normal.transpose() * j_theta;
    EXPECT_LT((hand - autodiff).norm(), 1e-12 * (1.0 + autodiff.norm()))
        << to_string(model) << " trial " << trial;

    // Central differences: step 1e-6 of the field, truncation error O(h^2) ~ 1e-12
    // relative, round-off ~ 1e-16 * field / h ~ 1e-10: tolerance 1e-6.
    const double h = 1e-6 * kField;
    for (int k = 0; k < kParameters; ++k) {
      Eigen::VectorXd plus = p, minus = p;
      plus(k) += h;
      minus(k) -= h;
      const double d_plus = EllipsoidProjector(from_parameters(model, plus.data()))
                                .project(raw)
                                .signed_distance;
      const double d_minus = EllipsoidProjector(from_parameters(model, minus.data()))
                                 .project(raw)
                                 .signed_distance;
      EXPECT_NEAR(hand(k), (d_plus - d_minus) / (2.0 * h), 1e-6)
          << to_string(model) << " trial " << trial << " parameter " << k;
    }
  }
}

TEST(DistanceJacobian, MatchesAutodiffAndCentralDifferences) {
  std::mt19937_64 rng(kSeed + 1);
  CheckDistanceJacobian<4>(Model::kSphere, rng);
  CheckDistanceJacobian<6>(Model::kDiagonal, rng);
  CheckDistanceJacobian<9>(Model::kSymmetric, rng);
}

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
