// The joint fit's analytic rows (src/gravity_fit_cost.h) against the autodiff functors
// of gravity_residuals.h, which state the residuals: the values, and the Jacobians in
// Ceres' tangent space (the quaternion's through the manifold's Plus Jacobian).
#include "gravity_fit_cost.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <memory>
#include <random>

#include "gravity_residuals.h"

namespace magcal::internal {
namespace {

// A parameter set away from any symmetry: an offset, a skewed W, a rotation of a few
// degrees and a dip of 55 deg.
Parameters some_parameters(std::mt19937_64* random) {
  std::normal_distribution<double> normal;
  Parameters p;
  p.offset = Eigen::Vector3d(30.0, -12.0, 8.0) +
             Eigen::Vector3d::NullaryExpr([&] { return normal(*random); });
  Eigen::Matrix3d w = Eigen::Matrix3d::Identity() / 45.0;
  w(0, 1) = w(1, 0) = 0.002;
  w(1, 2) = w(2, 1) = -0.001;
  w(2, 2) *= 1.1;
  p.upper = upper_triangle(w);
  const Eigen::Quaterniond q(
      Eigen::AngleAxisd(0.05, Eigen::Vector3d(1, -2, 3).normalized()));
  p.rotation[0] = q.w();
  p.rotation[1] = q.x();
  p.rotation[2] = q.y();
  p.rotation[3] = q.z();
  p.dip = 55.0 * 3.14159265358979323846 / 180.0;
  return p;
}

// The tangent Jacobian (b 3, W 6, quaternion tangent 3, dip 1) of an ambient row.
Eigen::Matrix<double, 1, 13> tangent_row(const AmbientRow& row, const Parameters& p) {
  Eigen::Matrix<double, 1, 13> t;
  t.head<9>() = row.head<9>().transpose();
  t.segment<3>(9) = row.segment<4>(9).transpose() * quaternion_plus_jacobian(p.rotation);
  t(12) = row(13);
  return t;
}

TEST(GravityFitCost, RowsMatchTheAutodiffResiduals) {
  std::mt19937_64 random(7);
  std::normal_distribution<double> normal;
  for (int trial = 0; trial < 50; ++trial) {
    Parameters p = some_parameters(&random);
    const RowParameters at(p);
    Eigen::Vector3d field = Eigen::Vector3d::NullaryExpr([&] { return normal(random); });
    field.normalize();
    const Eigen::Vector3d raw = p.offset + 45.0 * field + 0.3 * Eigen::Vector3d::Random();
    Eigen::Vector3d down = Eigen::Vector3d::NullaryExpr([&] { return normal(random); });
    down.normalize();
    const double target = 1.0003, sigma_m = 0.3, sigma_down = 0.004, weight_root = 1.3;

    AmbientRow row;
    const double magnitude = magnitude_row(raw, target, sigma_m, weight_root, at, &row);
    const std::unique_ptr<ceres::CostFunction> magnitude_cost(
        MagnitudeResidual::Create(raw, target, sigma_m, weight_root));
    double residual = 0.0;
    Eigen::Matrix<double, 1, 3, Eigen::RowMajor> jb;
    Eigen::Matrix<double, 1, 6, Eigen::RowMajor> jw;
    double* jacobians2[2] = {jb.data(), jw.data()};
    const double* blocks2[2] = {p.offset.data(), p.upper.data()};
    ASSERT_TRUE(magnitude_cost->Evaluate(blocks2, &residual, jacobians2));
    EXPECT_NEAR(magnitude, residual, 1e-10 * (1.0 + std::abs(residual)));
    EXPECT_LE((row.head<3>().transpose() - jb).norm(), 1e-8 * jb.norm()) << trial;
    EXPECT_LE((row.segment<6>(3).transpose() - jw).norm(), 1e-8 * jw.norm()) << trial;
    EXPECT_EQ(row.tail<5>().norm(), 0.0);

    const double dip_target = 1.0 + 0.01 * static_cast<double>(trial % 7);
    const double dip =
        dip_row(raw, down, sigma_m, sigma_down, weight_root, dip_target, at, &row);
    const std::unique_ptr<ceres::CostFunction> dip_cost(
        DipResidual::Create(raw, down, sigma_m, sigma_down, weight_root, dip_target));
    Eigen::Matrix<double, 1, 4, Eigen::RowMajor> jq;
    double jd = 0.0;
    double* jacobians4[4] = {jb.data(), jw.data(), jq.data(), &jd};
    const double* blocks4[4] = {p.offset.data(), p.upper.data(), p.rotation, &p.dip};
    ASSERT_TRUE(dip_cost->Evaluate(blocks4, &residual, jacobians4));
    EXPECT_NEAR(dip, residual, 1e-10 * (1.0 + std::abs(residual)));
    AmbientRow autodiff;
    autodiff << jb.transpose(), jw.transpose(), jq.transpose(), jd;
    const Eigen::Matrix<double, 1, 13> expected = tangent_row(autodiff, p);
    EXPECT_LE((tangent_row(row, p) - expected).norm(), 1e-8 * expected.norm())
        << trial << "\n"
        << tangent_row(row, p) << "\n"
        << expected;
  }
}

}  // namespace
}  // namespace magcal::internal
