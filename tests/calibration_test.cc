#include "magcal/calibration.h"

#include <limits>
#include <string>

#include <gtest/gtest.h>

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

}  // namespace
}  // namespace magcal
