#include "algebraic_fit.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <random>
#include <string>

namespace magcal::internal {
namespace {

// Property test over random truths (issue 2): offsets up to 4x the field radius,
// semi-axes / field in [0.6, 1.4] with random rotations, noise 0.1-1 % of the field.
constexpr int kTrials = 100;
constexpr std::uint32_t kSeed = 20260613;
constexpr double kField = 50.0;  // uT
constexpr int kSamples = 2000;
constexpr double kMaxOffsetOverField = 4.0;
constexpr double kMinSemiAxis = 0.6, kMaxSemiAxis = 1.4;
constexpr double kMinNoise = 0.001, kMaxNoise = 0.01;  // fraction of the field
// Tolerance per parameter: kSigmas standard deviations of the Cramer-Rao bound, times the
// efficiency loss of the algebraic fit, plus its O(sigma^2 / radius) bias.
//  - kSigmas = 5: 100 trials x 9 parameters = 900 draws; P(|z| > 5) = 5.7e-7 each.
//  - kAlgebraicInflation = 1.4: the algebraic fit weights each sample's distance by the
//    quadric's gradient, which varies over the ellipsoid by up to w_max / w_min =
//    (kMaxSemiAxis / kMinSemiAxis)^2 = 5.4. Least squares with such wrong weights loses
//    at most the Kantorovich factor (w_max + w_min) / (2 sqrt(w_max w_min)) = 1.38 in
//    standard deviation over the bound. (Measured worst |error| / sd here: 3.97.)
//  - bias: E|x|^2 = r^2 + 3 sigma^2 on a sphere, so radius and offset estimates shift by
//    up to ~ 3 sigma^2 / (2 r) along each axis; we allow 3 sigma^2 / r_min.
constexpr double kSigmas = 5.0;
constexpr double kAlgebraicInflation = 1.4;

struct Truth {
  Eigen::Vector3d offset;
  Eigen::Matrix3d shape;  // M: m = b + M u
  double noise_sigma;
};

Eigen::Matrix3d random_rotation(std::mt19937_64& rng) {
  std::normal_distribution<double> normal;
  Eigen::Quaterniond q(normal(rng), normal(rng), normal(rng), normal(rng));
  return q.normalized().toRotationMatrix();
}

Eigen::Vector3d random_unit(std::mt19937_64& rng) {
  std::normal_distribution<double> normal;
  Eigen::Vector3d v(normal(rng), normal(rng), normal(rng));
  return v.normalized();
}

Truth random_truth(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  Truth truth;
  truth.offset =
      random_unit(rng) * kMaxOffsetOverField * kField * std::cbrt(uniform(rng));
  Eigen::Vector3d semi_axes;
  for (int k = 0; k < 3; ++k) {
    semi_axes(k) = kField * (kMinSemiAxis + (kMaxSemiAxis - kMinSemiAxis) * uniform(rng));
  }
  const Eigen::Matrix3d rotation = random_rotation(rng);
  truth.shape = rotation * semi_axes.asDiagonal() * rotation.transpose();
  truth.noise_sigma = kField * (kMinNoise + (kMaxNoise - kMinNoise) * uniform(rng));
  return truth;
}

// Samples with directions uniform on the sphere (full coverage).
Eigen::Matrix3Xd sample(const Truth& truth, int n, std::mt19937_64& rng,
                        Eigen::Matrix3Xd* directions = nullptr) {
  std::normal_distribution<double> normal;
  Eigen::Matrix3Xd raw(3, n), u(3, n);
  for (int i = 0; i < n; ++i) {
    u.col(i) = random_unit(rng);
    const Eigen::Vector3d noise(normal(rng), normal(rng), normal(rng));
    raw.col(i) = truth.offset + truth.shape * u.col(i) + truth.noise_sigma * noise;
  }
  if (directions != nullptr) *directions = u;
  return raw;
}

// Cramer-Rao standard deviations of theta = (b, M_xx, M_xy, M_xz, M_yy, M_yz, M_zz).
// With the directions as nuisance, each sample informs theta only through the distance
// along the ellipsoid normal n_i = M^-1 u_i / |M^-1 u_i|: J_i = n_i^T d(b + M
// u_i)/dtheta.
Eigen::Matrix<double, 9, 1> crlb_sd(const Truth& truth, const Eigen::Matrix3Xd& u) {
  Eigen::Matrix<double, 9, 9> information = Eigen::Matrix<double, 9, 9>::Zero();
  const Eigen::Matrix3d shape_inverse = truth.shape.inverse();
  for (Eigen::Index i = 0; i < u.cols(); ++i) {
    const Eigen::Vector3d n = (shape_inverse * u.col(i)).normalized();
    const Eigen::Vector3d ui = u.col(i);
    Eigen::Matrix<double, 1, 9> j;
    j << n.transpose(), n(0) * ui(0), n(0) * ui(1) + n(1) * ui(0),
        n(0) * ui(2) + n(2) * ui(0), n(1) * ui(1), n(1) * ui(2) + n(2) * ui(1),
        n(2) * ui(2);
    information += j.transpose() * j;
  }
  information /= truth.noise_sigma * truth.noise_sigma;
  return information.inverse().diagonal().cwiseSqrt();
}

Eigen::Matrix<double, 9, 1> theta(const Eigen::Vector3d& b, const Eigen::Matrix3d& m) {
  Eigen::Matrix<double, 9, 1> t;
  t << b, m(0, 0), m(0, 1), m(0, 2), m(1, 1), m(1, 2), m(2, 2);
  return t;
}

void ExpectRecovers(const Truth& truth, const Eigen::Matrix3Xd& raw,
                    const Eigen::Matrix3Xd& directions, const std::string& label) {
  const AlgebraicFit fit = algebraic_fit(raw, Model::kSymmetric);
  ASSERT_EQ(fit.status, FitStatus::kOk) << label << ": " << fit.message;
  const Eigen::Matrix<double, 9, 1> error =
      theta(fit.centre, fit.shape) - theta(truth.offset, truth.shape);
  const Eigen::Matrix<double, 9, 1> sd = crlb_sd(truth, directions);
  const double r_min = truth.shape.eigenvalues().real().minCoeff();
  const double bias = 3.0 * truth.noise_sigma * truth.noise_sigma / r_min;
  for (int k = 0; k < 9; ++k) {
    EXPECT_LE(std::abs(error(k)), kSigmas * kAlgebraicInflation * sd(k) + bias)
        << label << " parameter " << k << " sd " << sd(k) << " bias " << bias;
  }
}

TEST(AlgebraicFit, RecoversRandomTruths) {
  std::mt19937_64 rng(kSeed);
  for (int trial = 0; trial < kTrials; ++trial) {
    const Truth truth = random_truth(rng);
    Eigen::Matrix3Xd directions;
    const Eigen::Matrix3Xd raw = sample(truth, kSamples, rng, &directions);
    ExpectRecovers(truth, raw, directions, "trial " + std::to_string(trial));
  }
}

TEST(AlgebraicFit, ExactOnNoiselessData) {
  std::mt19937_64 rng(kSeed + 1);
  Truth truth = random_truth(rng);
  truth.noise_sigma = 0.0;
  const Eigen::Matrix3Xd raw = sample(truth, 50, rng);
  const AlgebraicFit fit = algebraic_fit(raw, Model::kSymmetric);
  ASSERT_EQ(fit.status, FitStatus::kOk) << fit.message;
  // Round-off only: 1e-9 of the field after normalisation by a scale of ~field.
  EXPECT_LT((fit.centre - truth.offset).norm(), 1e-9 * kField);
  EXPECT_LT((fit.shape - truth.shape).norm(), 1e-9 * kField);
}

TEST(AlgebraicFit, SphereAndDiagonalModels) {
  std::mt19937_64 rng(kSeed + 2);
  Truth truth;
  truth.offset = Eigen::Vector3d(30.0, -80.0, 10.0);
  truth.shape = Eigen::Vector3d(40.0, 55.0, 60.0).asDiagonal();
  truth.noise_sigma = 0.0;
  const Eigen::Matrix3Xd raw = sample(truth, 200, rng);
  const AlgebraicFit diagonal = algebraic_fit(raw, Model::kDiagonal);
  ASSERT_EQ(diagonal.status, FitStatus::kOk) << diagonal.message;
  EXPECT_LT((diagonal.centre - truth.offset).norm(), 1e-9 * kField);
  EXPECT_LT((diagonal.shape - truth.shape).norm(), 1e-9 * kField);
  // The diagonal model keeps the shape axis-aligned.
  EXPECT_EQ(diagonal.shape(0, 1), 0.0);

  truth.shape = 45.0 * Eigen::Matrix3d::Identity();
  const Eigen::Matrix3Xd sphere_raw = sample(truth, 200, rng);
  const AlgebraicFit sphere = algebraic_fit(sphere_raw, Model::kSphere);
  ASSERT_EQ(sphere.status, FitStatus::kOk) << sphere.message;
  EXPECT_LT((sphere.centre - truth.offset).norm(), 1e-9 * kField);
  EXPECT_LT((sphere.shape - truth.shape).norm(), 1e-9 * kField);
}

TEST(AlgebraicFit, HyperboloidIsNotAnEllipsoid) {
  // Samples on the one-sheet hyperboloid x^2 + y^2 - z^2 = 1.
  std::mt19937_64 rng(kSeed + 3);
  std::uniform_real_distribution<double> angle(0.0, 2.0 * M_PI), height(-1.0, 1.0);
  Eigen::Matrix3Xd raw(3, 300);
  for (int i = 0; i < raw.cols(); ++i) {
    const double z = height(rng), a = angle(rng), r = std::sqrt(1.0 + z * z);
    raw.col(i) << r * std::cos(a), r * std::sin(a), z;
  }
  const AlgebraicFit fit = algebraic_fit(raw, Model::kSymmetric);
  EXPECT_EQ(fit.status, FitStatus::kNotEllipsoid);
  EXPECT_NE(fit.message.find("not an ellipsoid"), std::string::npos) << fit.message;
}

TEST(AlgebraicFit, TooFewSamplesForTheModel) {
  std::mt19937_64 rng(kSeed + 4);
  const Eigen::Matrix3Xd raw = sample(random_truth(rng), 9, rng);
  EXPECT_EQ(algebraic_fit(raw, Model::kSymmetric).status, FitStatus::kTooFewSamples);
  EXPECT_EQ(algebraic_fit(raw, Model::kSphere).status, FitStatus::kOk);
}

TEST(CheckDegenerate, TooFewSamples) {
  std::string message;
  const Eigen::Matrix3Xd raw = Eigen::Matrix3Xd::Random(3, 9);
  EXPECT_EQ(check_degenerate(raw, 10, &message), FitStatus::kTooFewSamples);
  EXPECT_NE(message.find("only 9 samples"), std::string::npos) << message;
  EXPECT_EQ(check_degenerate(Eigen::Matrix3Xd(3, 0), 10, &message),
            FitStatus::kTooFewSamples);
}

TEST(CheckDegenerate, IdenticalSamples) {
  std::string message;
  const Eigen::Matrix3Xd raw = Eigen::Vector3d(1.0, 2.0, 3.0).replicate(1, 100);
  EXPECT_EQ(check_degenerate(raw, 10, &message), FitStatus::kDegenerate);
  EXPECT_NE(message.find("identical"), std::string::npos) << message;
  EXPECT_EQ(check_degenerate(Eigen::Matrix3Xd::Zero(3, 100), 10, &message),
            FitStatus::kDegenerate);
}

TEST(CheckDegenerate, CollinearAndCoplanar) {
  std::string message;
  Eigen::Matrix3Xd line(3, 100), plane(3, 100);
  for (int i = 0; i < 100; ++i) {
    line.col(i) = Eigen::Vector3d(1.0, 2.0, 3.0) * (i - 50.0);
    plane.col(i) << 40.0 * std::cos(0.1 * i), 40.0 * std::sin(0.1 * i), 5.0;
  }
  EXPECT_EQ(check_degenerate(line, 10, &message), FitStatus::kDegenerate);
  EXPECT_NE(message.find("collinear"), std::string::npos) << message;
  EXPECT_EQ(check_degenerate(plane, 10, &message), FitStatus::kDegenerate);
  EXPECT_NE(message.find("coplanar"), std::string::npos) << message;
}

TEST(CheckDegenerate, StaticNoise) {
  std::mt19937_64 rng(kSeed + 5);
  std::normal_distribution<double> normal;
  Eigen::Matrix3Xd raw(3, 500);
  for (int i = 0; i < raw.cols(); ++i) {
    raw.col(i) = Eigen::Vector3d(20.0, -5.0, 40.0) +
                 0.3 * Eigen::Vector3d(normal(rng), normal(rng), normal(rng));
  }
  std::string message;
  EXPECT_EQ(check_degenerate(raw, 10, &message), FitStatus::kDegenerate);
  EXPECT_NE(message.find("static noise"), std::string::npos) << message;
}

TEST(CheckDegenerate, NonFinite) {
  Eigen::Matrix3Xd raw = Eigen::Matrix3Xd::Random(3, 50);
  raw(1, 17) = std::nan("");
  std::string message;
  EXPECT_EQ(check_degenerate(raw, 10, &message), FitStatus::kDegenerate);
  EXPECT_NE(message.find("sample 17"), std::string::npos) << message;
}

TEST(CheckDegenerate, AcceptsAGoodSphere) {
  std::mt19937_64 rng(kSeed + 6);
  const Eigen::Matrix3Xd raw = sample(random_truth(rng), 100, rng);
  std::string message = "stale";
  EXPECT_EQ(check_degenerate(raw, 10, &message), FitStatus::kOk);
  EXPECT_TRUE(message.empty());
}

}  // namespace
}  // namespace magcal::internal
