// save_calibration() (json.h): the apps' rule for outputs, from the library. A file is
// written whole or not at all, an existing one is replaced only when asked, and a
// recording in progress never.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/file.h>
#include <unistd.h>

#include <filesystem>
#include <string>

#include "magcal/json.h"
#include "support/files.h"

namespace magcal {
namespace {

namespace fs = std::filesystem;
using testing::Slurp;
using testing::Spit;

class SaveCalibrationTest : public testing::ScratchFolderTest {
 protected:
  SaveCalibrationTest() : ScratchFolderTest("save_calibration_test") {
    calibration_.offset = Eigen::Vector3d(-14.27, 0.37, -74.57);
    calibration_.soft_iron << 1.02, 0.03, -0.02, 0.03, 0.97, 0.04, -0.02, 0.04, 1.11;
    calibration_.field_strength = 48.5;
    calibration_.raw_units = "uT";
    calibration_.field_units = "uT";
  }
  std::string File(const std::string& name) const { return Path(name).string(); }

  Calibration calibration_;
};

TEST_F(SaveCalibrationTest, WritesWhatLoadCalibrationReads) {
  std::string error;
  ASSERT_EQ(save_calibration(File("cal.json"), calibration_, false, &error),
            SaveStatus::kSaved)
      << error;
  EXPECT_EQ(Slurp(File("cal.json")), to_json(calibration_));
  Calibration loaded;
  ASSERT_TRUE(load_calibration(File("cal.json"), &loaded, &error)) << error;
  EXPECT_EQ(loaded.offset, calibration_.offset);
  EXPECT_EQ(loaded.soft_iron, calibration_.soft_iron);
  EXPECT_EQ(loaded.field_strength, calibration_.field_strength);
  EXPECT_EQ(loaded.raw_units, "uT");
  EXPECT_EQ(FileCount(), 1) << "no temporary left behind";

  // With a summary, the file is what to_json() with it gives (magcal_fit -o's).
  FitSummary summary;
  summary.status = FitStatus::kOk;
  summary.calibration = calibration_;
  summary.samples_used = 1234;
  ASSERT_EQ(save_calibration(File("fit.json"), calibration_, &summary, nullptr, nullptr,
                             false, &error),
            SaveStatus::kSaved)
      << error;
  EXPECT_EQ(Slurp(File("fit.json")), to_json(calibration_, &summary));
}

TEST_F(SaveCalibrationTest, NeverReplacesWithoutOverwrite) {
  Spit(File("cal.json"), "a user's file");
  std::string error;
  EXPECT_EQ(save_calibration(File("cal.json"), calibration_, false, &error),
            SaveStatus::kExists);
  EXPECT_NE(error.find(File("cal.json") + " exists"), std::string::npos) << error;
  EXPECT_EQ(Slurp(File("cal.json")), "a user's file");
  EXPECT_EQ(FileCount(), 1);

  // A dangling symlink exists too: nothing is written through it.
  fs::create_symlink(File("nowhere"), File("link.json"));
  EXPECT_EQ(save_calibration(File("link.json"), calibration_, false, nullptr),
            SaveStatus::kExists);
  EXPECT_FALSE(fs::exists(File("nowhere")));

  EXPECT_EQ(save_calibration(File("cal.json"), calibration_, true, &error),
            SaveStatus::kSaved)
      << error;
  EXPECT_EQ(Slurp(File("cal.json")), to_json(calibration_));
}

TEST_F(SaveCalibrationTest, NeverReplacesARecordingInProgress) {
  Spit(File("log.csv"), "t_s,x,y,z\n");
  const int fd = open(File("log.csv").c_str(), O_WRONLY | O_APPEND);
  ASSERT_GE(fd, 0);
  ASSERT_EQ(flock(fd, LOCK_EX | LOCK_NB), 0);  // as magcal_log holds its CSV
  std::string error;
  EXPECT_EQ(save_calibration(File("log.csv"), calibration_, true, &error),
            SaveStatus::kInProgress);
  EXPECT_NE(error.find("recording in progress"), std::string::npos) << error;
  EXPECT_EQ(Slurp(File("log.csv")), "t_s,x,y,z\n");
  close(fd);
  EXPECT_EQ(FileCount(), 1) << "no temporary left behind";
}

TEST_F(SaveCalibrationTest, AFailureLeavesNothing) {
  std::string error;
  EXPECT_EQ(save_calibration(File("missing/cal.json"), calibration_, false, &error),
            SaveStatus::kFailed);
  EXPECT_EQ(error.rfind("cannot create '" + File("missing/cal.json") + "': ", 0), 0u)
      << error;
  EXPECT_EQ(FileCount(), 0);
}

}  // namespace
}  // namespace magcal
