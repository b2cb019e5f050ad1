#include "magcal/calibration.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <limits>
#include <string>

namespace magcal {
namespace {

TEST(Calibration, ApplySubtractsOffsetThenScales) {
  Calibration calibration;
  calibration.offset = Eigen::Vector3d(1.0, -2.0, 3.0);
  calibration.soft_iron = Eigen::Vector3d(2.0, 1.0, 0.5).asDiagonal();
  const Eigen::Vector3d h = calibration.apply(Eigen::Vector3d(2.0, 0.0, 5.0));
  EXPECT_DOUBLE_EQ(h.x(), 2.0);
  EXPECT_DOUBLE_EQ(h.y(), 2.0);
  EXPECT_DOUBLE_EQ(h.z(), 1.0);
}

TEST(Calibration, BatchApplyMatchesSingle) {
  Calibration calibration;
  calibration.offset = Eigen::Vector3d(0.5, 0.25, -1.0);
  calibration.soft_iron << 1.1, 0.1, 0.0, 0.1, 0.9, 0.05, 0.0, 0.05, 1.0;
  Eigen::Matrix3Xd raw(3, 4);
  raw << 1, 2, 3, 4, -1, -2, -3, -4, 0.5, 0.0, 7.0, -2.0;
  const Eigen::Matrix3Xd batch = calibration.apply_batch(raw);
  for (int i = 0; i < raw.cols(); ++i) {
    EXPECT_TRUE(batch.col(i).isApprox(calibration.apply(Eigen::Vector3d(raw.col(i)))));
  }
}

// h = R W (m - b): the alignment rotates the calibrated field of the same calibration
// without it, exactly (R applied last), for one sample and for a batch.
TEST(Calibration, ApplyWithAlignmentIsRTimesApplyWithout) {
  Calibration without;
  without.offset = Eigen::Vector3d(0.5, 0.25, -1.0);
  without.soft_iron << 1.1, 0.1, 0.0, 0.1, 0.9, 0.05, 0.0, 0.05, 1.0;
  const Eigen::Matrix3d r =
      Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  Calibration with = without;
  with.alignment = r;
  with.dip = Dip{60.0, DipSource::kGiven};  // describes the field: apply ignores it
  EXPECT_EQ(without.rotation(), Eigen::Matrix3d::Identity());
  EXPECT_EQ(with.rotation(), r);
  Eigen::Matrix3Xd raw(3, 4);
  raw << 1, 2, 3, 4, -1, -2, -3, -4, 0.5, 0.0, 7.0, -2.0;
  const Eigen::Matrix3Xd batch = with.apply_batch(raw);
  for (int i = 0; i < raw.cols(); ++i) {
    const Eigen::Vector3d m = raw.col(i);
    const Eigen::Vector3d expected = r * without.apply(m);
    EXPECT_EQ(with.apply(m), expected);
    EXPECT_EQ(Eigen::Vector3d(batch.col(i)), expected);
    EXPECT_NEAR(with.apply(m).norm(), without.apply(m).norm(), 1e-12);
  }
  std::string error;
  EXPECT_TRUE(with.Validate(&error)) << error;
}

TEST(Calibration, ValidateRefusesAnAlignmentThatIsNotARotation) {
  Calibration c;
  std::string error;
  c.alignment = Eigen::Matrix3d::Identity();
  EXPECT_TRUE(c.Validate(&error)) << error;
  c.alignment->col(2) *= -1.0;  // a reflection: orthonormal, det -1
  EXPECT_FALSE(c.Validate(&error));
  EXPECT_NE(error.find("alignment is not a rotation: its determinant is -1"),
            std::string::npos)
      << error;
  c.alignment = 1.001 * Eigen::Matrix3d::Identity();
  EXPECT_FALSE(c.Validate(&error));
  EXPECT_NE(error.find("alignment is not a rotation: R^T R differs"), std::string::npos)
      << error;
  // Within the tolerance: a rotation rounded to 6 decimals.
  c.alignment =
      (Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitX()).toRotationMatrix() * 1e6)
          .array()
          .round() /
      1e6;
  EXPECT_TRUE(c.Validate(&error)) << error;
  c.alignment->setIdentity();
  (*c.alignment)(1, 1) = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(c.Validate(&error));
  EXPECT_NE(error.find("alignment has a non-finite value"), std::string::npos) << error;
  c.alignment.reset();
  c.dip = Dip{90.5, DipSource::kEstimated};
  EXPECT_FALSE(c.Validate(&error));
  EXPECT_NE(error.find("dip must be"), std::string::npos) << error;
  c.dip->degrees = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(c.Validate(&error));
  c.dip->degrees = -90.0;
  EXPECT_TRUE(c.Validate(&error)) << error;
}

TEST(Calibration, ValidateRejectsEachBadField) {
  std::string error;
  Calibration good;
  EXPECT_TRUE(good.Validate(&error)) << error;

  Calibration bad = good;
  bad.offset.x() = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(bad.Validate(&error));
  EXPECT_NE(error.find("offset"), std::string::npos);

  bad = good;
  bad.soft_iron(0, 1) = 0.5;
  EXPECT_FALSE(bad.Validate(&error));
  EXPECT_NE(error.find("symmetric"), std::string::npos);

  bad = good;
  bad.soft_iron(2, 2) = -1.0;
  EXPECT_FALSE(bad.Validate(&error));
  EXPECT_NE(error.find("positive definite"), std::string::npos);

  bad = good;
  bad.field_strength = 0.0;
  EXPECT_FALSE(bad.Validate(&error));
  EXPECT_NE(error.find("field_strength"), std::string::npos);
}

// A hand-edited file with offset 1e200 and W = 1e200 I used to pass and make --apply
// write -inf. Validate bounds magnitudes to what fit() can produce (Calibration's
// kMax... constants), so W (m - b) stays finite in double.
TEST(Calibration, ValidateBoundsMagnitudes) {
  std::string error;
  Calibration huge;
  huge.offset.setConstant(1e200);
  huge.soft_iron *= 1e200;
  EXPECT_FALSE(huge.Validate(&error));
  EXPECT_NE(error.find("offset"), std::string::npos) << error;

  Calibration bad;
  bad.soft_iron *= 1e200;
  EXPECT_FALSE(bad.Validate(&error));
  EXPECT_NE(error.find("soft_iron"), std::string::npos) << error;
  bad = Calibration();
  bad.soft_iron *= 1e-60;
  EXPECT_FALSE(bad.Validate(&error));
  EXPECT_NE(error.find("soft_iron"), std::string::npos) << error;
  for (double field : {1e-30, 1e30}) {
    bad = Calibration();
    bad.field_strength = field;
    EXPECT_FALSE(bad.Validate(&error)) << field;
    EXPECT_NE(error.find("field_strength"), std::string::npos) << error;
  }

  // The extremes fit() accepts: typical magnitude 1e-20 with --field 1e20 gives
  // W = 1e40 I; magnitudes 1e20 give offsets and field strengths of 1e20.
  Calibration extreme;
  extreme.soft_iron *= 1e40;
  extreme.field_strength = 1e20;
  extreme.offset.setConstant(-1e20);
  EXPECT_TRUE(extreme.Validate(&error)) << error;
  extreme.soft_iron = Eigen::Matrix3d::Identity() * 1e-40;
  extreme.field_strength = 1e-20;
  EXPECT_TRUE(extreme.Validate(&error)) << error;
  const Eigen::Vector3d h = huge.apply(Eigen::Vector3d(1e9, 0, 0));
  EXPECT_FALSE(h.allFinite());  // what the bound prevents
}

}  // namespace
}  // namespace magcal
