// heading_difference_deg (magcal/compare.h): the angle between the headings two
// calibrations give, against closed forms.
#include "magcal/compare.h"

#include <gtest/gtest.h>

#include <cmath>

#include "magcal/simulate.h"

namespace magcal {
namespace {

constexpr double kPi = 3.14159265358979323846;

TEST(HeadingDifference, IsZeroForTheSameCalibrationWhateverTheScale) {
  const Calibration a = thesis_truth();
  EXPECT_NEAR(heading_difference_deg(a, a), 0.0, 1e-9);
  Calibration scaled = a;  // W and F scaled together: the same directions
  scaled.soft_iron *= 2.0;
  scaled.field_strength *= 2.0;
  EXPECT_NEAR(heading_difference_deg(a, scaled), 0.0, 1e-9);
}

TEST(HeadingDifference, OffsetShiftOnASphereHasItsClosedForm) {
  // On a sphere of radius r, an offset error d turns the direction u by about
  // |P_u d| / r, whose mean square over the sphere is (2/3) |d|^2 / r^2 (docs/bound.md).
  Calibration a;
  a.offset = Eigen::Vector3d(10.0, -20.0, 30.0);
  a.soft_iron = Eigen::Matrix3d::Identity();
  a.field_strength = 50.0;
  Calibration b = a;
  b.offset += Eigen::Vector3d(0.05, 0.0, 0.0);  // 1e-3 of the radius: first order holds
  const double expected = std::sqrt(2.0 / 3.0) * 0.05 / 50.0 * 180.0 / kPi;
  EXPECT_NEAR(heading_difference_deg(a, b), expected, 0.01 * expected);
}

TEST(HeadingDifference, RotationByAnAngleTurnsEveryDirection) {
  // W' = R W: every calibrated direction turns by the angle about the axis, so the RMS
  // over the sphere is angle x sqrt(mean sin^2 of the angle to the axis) = angle x
  // sqrt(2/3), to first order.
  const Calibration a = thesis_truth();
  Calibration b = a;
  const double angle = 0.5 * kPi / 180.0;
  b.soft_iron =
      Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitZ()).toRotationMatrix() * a.soft_iron;
  EXPECT_NEAR(heading_difference_deg(a, b), 0.5 * std::sqrt(2.0 / 3.0), 0.005);
}

}  // namespace
}  // namespace magcal
