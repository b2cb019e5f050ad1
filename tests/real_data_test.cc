// Real recordings (../shared/data/real, README there): each gives a sensible calibration
// (the field-magnitude spread shrinks to a few percent) or, for the single-axis sweeps,
// a clear refusal. Skips when the folder is absent.
#include <gtest/gtest.h>

#include <filesystem>
#include <ostream>
#include <string>

#include "magcal/fit.h"
#include "magcal/read.h"

namespace magcal {
namespace {

struct Recording {
  std::string path;  // relative to MAGCAL_REAL_DATA_DIR
  bool expect_ok;
  // For accepted recordings: the largest sensible RMS of |h| - field after calibration,
  // in % of the field. Set per recording from its sensor class and noise (SOURCE.txt):
  // 1 % for a clean HMC5883L full sphere (quantisation 0.2 % of its field), 3 % for the
  // small integer-count and factory-calibrated logs, 8 % for the deliberately noisy QMC
  // log.
  double max_rms_after_percent;
};

// The recording's file stem ("full-sphere_hmc5883l"), as gtest prints the parameter.
// The suite keeps gtest's numeric names (/0, /1...) on purpose: gtest_discover_tests
// then names each ctest test ".../CalibratesOrRefusesClearly/<stem>". With a custom name
// generator CMake cannot strip the "# GetParam() = ..." comment and keeps it in the name.
void PrintTo(const Recording& recording, std::ostream* out) {
  *out << std::filesystem::path(recording.path).stem().string();
}

class RealData : public ::testing::TestWithParam<Recording> {};

TEST_P(RealData, CalibratesOrRefusesClearly) {
  const Recording& recording = GetParam();
  const std::filesystem::path path =
      std::filesystem::path(MAGCAL_REAL_DATA_DIR) / recording.path;
  if (!std::filesystem::exists(path)) {
    GTEST_SKIP() << "real data not found at " << path << " (../shared/data/real)";
  }
  Samples samples;
  const ReadReport report = read_samples(path.string(), ReadOptions(), &samples);
  ASSERT_TRUE(report.ok()) << report.message;
  const FitSummary summary = fit(samples.raw, FitOptions());
  std::printf("%s: %s\n", recording.path.c_str(), summary.BriefReport().c_str());
  if (!recording.expect_ok) {
    EXPECT_FALSE(summary.ok()) << summary.message;
    EXPECT_FALSE(summary.message.empty());
    return;
  }
  ASSERT_TRUE(summary.ok()) << to_string(summary.status) << ": " << summary.message;
  EXPECT_LT(summary.rms_after_percent, recording.max_rms_after_percent);
  EXPECT_LT(summary.rms_after_percent, summary.rms_before_percent);
  EXPECT_LT(summary.predicted_heading_error_deg, FitOptions().max_heading_error_deg);
}

INSTANTIATE_TEST_SUITE_P(
    Recordings, RealData,
    ::testing::Values(
        Recording{"hmc5883l_sensor_fusion/full-sphere_hmc5883l.csv", true, 1.0},
        Recording{"hmc5883l_sensor_fusion/pan-along-z-pointing-up_hmc5883l.csv", false,
                  0},
        Recording{
            "hmc5883l_sensor_fusion/rotate-ccw-around-x-pointing-forward_hmc5883l.csv",
            false, 0},
        Recording{"qmc5883l_gy273/filtered_raw_data.csv", true, 4.0},
        Recording{"qmc5883l_gy273/noisy_raw_data.csv", true, 8.0},
        Recording{"hmc5843_magcal/mag.txt", true, 3.0},
        Recording{"counts_ellipsoid_fit_python/mag_out.txt", true, 3.0},
        Recording{"broad_trial21/21_undisturbed_fast_combined_mag.csv", true, 3.0}));

TEST(RealData, RollAndTiltIsEitherGoodOrRefused) {
  // 45/90 degree roll and tilt: partial coverage (about 35 % of the cells). Either a
  // refusal that says what to do (coverage and the hint), or a fit that meets the
  // clean-sensor figure.
  const std::filesystem::path path =
      std::filesystem::path(MAGCAL_REAL_DATA_DIR) /
      "hmc5883l_sensor_fusion/roll-and-tilt-at-45-90_hmc5883l.csv";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "real data not found at " << path;
  Samples samples;
  ASSERT_TRUE(read_samples(path.string(), ReadOptions(), &samples).ok());
  const FitSummary summary = fit(samples.raw, FitOptions());
  if (summary.ok()) {
    EXPECT_LT(summary.rms_after_percent, 1.0);
  } else {
    // The refusal names the coverage and what to do (the coverage hint).
    EXPECT_NE(summary.message.find("coverage"), std::string::npos) << summary.message;
    EXPECT_FALSE(summary.coverage.hints.empty()) << summary.message;
  }
}

}  // namespace
}  // namespace magcal
