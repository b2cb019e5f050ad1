// Real recordings (../shared/data/real, README there): each gives a sensible calibration
// (the field-magnitude spread shrinks to a few percent) or, for the single-axis sweeps,
// a clear refusal. Skips when the folder is absent.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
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

// The samples of one recording of the HMC5883L set, or an empty matrix when absent.
Eigen::Matrix3Xd hmc5883l(const std::string& stem) {
  const std::filesystem::path path = std::filesystem::path(MAGCAL_REAL_DATA_DIR) /
                                     ("hmc5883l_sensor_fusion/" + stem + ".csv");
  Samples samples;
  if (!std::filesystem::exists(path) ||
      !read_samples(path.string(), ReadOptions(), &samples).ok()) {
    return Eigen::Matrix3Xd();
  }
  return samples.raw;
}

TEST(RealData, RollAndTiltIsEitherHonestOrRefused) {
  // 45/90 degree roll and tilt: partial coverage (about 35 % of the cells). Either a
  // refusal that says what to do (coverage and the hint), or a fit whose predicted
  // direction error holds against the same sensor's full-sphere calibration (within 2x,
  // over the full sphere's samples: measured 1.34 deg against 0.77 predicted).
  const Eigen::Matrix3Xd raw = hmc5883l("roll-and-tilt-at-45-90_hmc5883l");
  const Eigen::Matrix3Xd sphere = hmc5883l("full-sphere_hmc5883l");
  if (raw.cols() == 0 || sphere.cols() == 0) {
    GTEST_SKIP() << "real data not found in " << MAGCAL_REAL_DATA_DIR;
  }
  const FitSummary summary = fit(raw, FitOptions());
  if (!summary.ok()) {
    EXPECT_NE(summary.message.find("coverage"), std::string::npos) << summary.message;
    EXPECT_FALSE(summary.coverage.hints.empty()) << summary.message;
    return;
  }
  const FitSummary reference = fit(sphere, FitOptions());
  ASSERT_TRUE(reference.ok()) << reference.message;
  double sum = 0.0;
  for (Eigen::Index i = 0; i < sphere.cols(); ++i) {
    const Eigen::Vector3d a = summary.calibration.apply(sphere.col(i)).normalized();
    const Eigen::Vector3d b = reference.calibration.apply(sphere.col(i)).normalized();
    const double angle = std::atan2(a.cross(b).norm(), a.dot(b));
    sum += angle * angle;
  }
  const double measured = std::sqrt(sum / static_cast<double>(sphere.cols())) * 180.0 /
                          3.14159265358979323846;
  std::printf("roll and tilt: %.3f deg from the full-sphere fit, predicted %.3f deg\n",
              measured, summary.predicted_direction_error_deg);
  EXPECT_LT(summary.rms_after_percent, 3.0);
  EXPECT_GE(measured / summary.predicted_direction_error_deg, 0.5);
  EXPECT_LE(measured / summary.predicted_direction_error_deg, 2.0);
}

TEST(RealData, ShortLogsAreToldHowToTurn) {
  // Issue 12, part 5: the diagnosis of the rotation comes first, whatever stage fails.
  // The pan's samples span a few degrees of field direction (sd 0.06 of a 0.54 gauss
  // field): its robust centre lies inside the patch, so the raw coverage about it sees
  // no weak axis; about the algebraic sphere's centre the directions barely change.
  const Eigen::Matrix3Xd pan = hmc5883l("pan-along-z-pointing-up_hmc5883l");
  const Eigen::Matrix3Xd about_x =
      hmc5883l("rotate-ccw-around-x-pointing-forward_hmc5883l");
  if (pan.cols() == 0 || about_x.cols() == 0) {
    GTEST_SKIP() << "real data not found in " << MAGCAL_REAL_DATA_DIR;
  }
  const FitSummary panned = fit(pan, FitOptions());
  ASSERT_FALSE(panned.ok());
  EXPECT_NE(panned.message.find("the field direction barely changed: rotate about"),
            std::string::npos)
      << panned.message;
  EXPECT_EQ(panned.message.find("coverage"), 0u) << panned.message;
  const FitSummary turned = fit(about_x, FitOptions());
  ASSERT_FALSE(turned.ok());
  EXPECT_NE(turned.message.find("only about the X axis"), std::string::npos)
      << turned.message;
}

}  // namespace
}  // namespace magcal
