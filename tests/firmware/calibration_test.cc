// The on-device calibration h = R W (m - b) and the compiled-in header.
#include "calibration.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>

#include "calibration_example.h"

namespace magcal::firmware_test {
namespace {

TEST(FirmwareCalibrationTest, ApplyMatchesTheModelInDouble) {
  constexpr int kTrials = 1000;
  constexpr unsigned kSeed = 11;
  // Inputs up to 100 uT, entries of W up to 1.5: each output is three products and
  // sums of floats below ~450 uT, so float rounding errs below 450 * 6e-8 * 8 ~ 2e-4.
  constexpr double kTolerance_uT = 2e-4;
  std::mt19937 random(kSeed);
  std::uniform_real_distribution<float> field(-100.0f, 100.0f);
  std::uniform_real_distribution<float> entry(-0.2f, 0.2f);
  for (int trial = 0; trial < kTrials; ++trial) {
    FirmwareCalibration c{};
    for (int i = 0; i < 3; ++i) {
      c.offset[i] = field(random) * 0.5f;
      for (int j = 0; j <= i; ++j) {
        c.soft_iron[i][j] = c.soft_iron[j][i] = (i == j ? 1.0f : 0.0f) + entry(random);
      }
    }
    const float raw[3] = {field(random), field(random), field(random)};
    float out[3];
    calibration_apply(&c, raw, out);
    for (int row = 0; row < 3; ++row) {
      double expected = 0;
      for (int col = 0; col < 3; ++col) {
        expected += double{c.soft_iron[row][col]} * (double{raw[col]} - c.offset[col]);
      }
      EXPECT_NEAR(out[row], expected, kTolerance_uT);
    }
  }
}

// h = R W (m - b): with aligned set, R times the result without it (float rounding
// only); a zero-initialised calibration has no alignment.
TEST(FirmwareCalibrationTest, AlignmentRotatesTheCalibratedField) {
  FirmwareCalibration c{};
  const float w[3][3] = {
      {1.02f, 0.01f, -0.02f}, {0.01f, 0.98f, 0.03f}, {-0.02f, 0.03f, 1.0f}};
  std::memcpy(c.soft_iron, w, sizeof w);
  c.offset[0] = 20.0f;
  c.offset[2] = -30.0f;
  c.field_strength = 48.5f;
  const float raw[3] = {31.0f, -22.5f, 4.0f};
  float plain[3], rotated[3];
  calibration_apply(&c, raw, plain);
  // The AK8963 -> accelerometer axes: exact in float.
  const float p[3][3] = {{0.0f, 1.0f, 0.0f}, {1.0f, 0.0f, 0.0f}, {0.0f, 0.0f, -1.0f}};
  c.aligned = 1u;
  std::memcpy(c.alignment, p, sizeof p);
  calibration_apply(&c, raw, rotated);
  EXPECT_EQ(rotated[0], plain[1]);
  EXPECT_EQ(rotated[1], plain[0]);
  EXPECT_EQ(rotated[2], -plain[2]);
  // A general rotation: within float rounding of R times the plain result.
  const double angle = 0.3;
  const float r[3][3] = {
      {1.0f, 0.0f, 0.0f},
      {0.0f, static_cast<float>(std::cos(angle)), static_cast<float>(-std::sin(angle))},
      {0.0f, static_cast<float>(std::sin(angle)), static_cast<float>(std::cos(angle))}};
  std::memcpy(c.alignment, r, sizeof r);
  calibration_apply(&c, raw, rotated);
  for (int row = 0; row < 3; ++row) {
    double expected = 0;
    for (int col = 0; col < 3; ++col) expected += double{r[row][col]} * plain[col];
    EXPECT_NEAR(rotated[row], expected, 1e-5);
  }
}

TEST(FirmwareCalibrationTest, CompiledInCalibrationIsTheExampleHeader) {
  const float offset[3] = MAGCAL_CAL_OFFSET;
  const float soft_iron[3][3] = MAGCAL_CAL_SOFT_IRON;
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(kCompiledCalibration.offset[i], offset[i]);
    for (int j = 0; j < 3; ++j) {
      EXPECT_EQ(kCompiledCalibration.soft_iron[i][j], soft_iron[i][j]);
      EXPECT_EQ(soft_iron[i][j], soft_iron[j][i]) << "W must be symmetric";
    }
  }
  EXPECT_EQ(kCompiledCalibration.field_strength, MAGCAL_CAL_FIELD_STRENGTH);
  // The example predates MAGCAL_CAL_ALIGNMENT: R = I, not applied.
  EXPECT_EQ(kCompiledCalibration.aligned, 0u);
}

}  // namespace
}  // namespace magcal::firmware_test
