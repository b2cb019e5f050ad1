// The README's library example (read, fit, save, apply), compiled and run here: every
// line of README.md's first cpp block under "## The library" appears, in order, between
// this file's README-BEGIN and README-END markers (the test adds its checks between
// them), so the README cannot show code that does not build or work.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "magcal/simulate.h"
#include "support/files.h"

// clang-format off
// README-BEGIN
#include "magcal/fit.h"
#include "magcal/json.h"
#include "magcal/read.h"

namespace {
void ReadmeExample(const Eigen::Vector3d& raw) {
magcal::Samples samples;
magcal::ReadReport read = magcal::read_samples("data.csv", magcal::ReadOptions{}, &samples);
if (!read.ok()) { /* read.message says why */ }
  ASSERT_TRUE(read.ok()) << read.message;
magcal::FitOptions options;
options.raw_units = samples.units;
magcal::FitSummary fit = magcal::fit(samples.raw, options);
if (!fit.ok()) { /* fit.message: why the data cannot support a calibration */ }
  ASSERT_TRUE(fit.ok()) << fit.message;
std::string error;
  const magcal::SaveStatus saved =
magcal::save_calibration("cal.json", fit.calibration, &fit, &read, &samples,
                         /*overwrite=*/false, &error);
  ASSERT_EQ(saved, magcal::SaveStatus::kSaved) << error;

magcal::Calibration cal;                           // later, where it is used:
if (!magcal::load_calibration("cal.json", &cal, &error)) { /* error names the field */ }
  ASSERT_EQ(error, "");
Eigen::Vector3d h = cal.apply(raw);                // h = W (raw - b)
// README-END
  EXPECT_EQ(cal.raw_units, "uT");
  EXPECT_NEAR(h.norm(), cal.field_strength, 0.05 * cal.field_strength);
}
// clang-format on

// The README's lines of its library block, without blank ones and surrounding spaces.
std::vector<std::string> ReadmeBlock() {
  std::istringstream readme(
      magcal::testing::Slurp(std::string(MAGCAL_SOURCE_DIR) + "/README.md"));
  std::vector<std::string> lines;
  bool under_heading = false, in_block = false;
  for (std::string line; std::getline(readme, line);) {
    if (line == "## The library") {
      under_heading = true;
    } else if (under_heading && !in_block && line.rfind("```cpp", 0) == 0) {
      in_block = true;
    } else if (in_block && line.rfind("```", 0) == 0) {
      break;
    } else if (in_block && line.find_first_not_of(' ') != std::string::npos) {
      lines.push_back(line.substr(line.find_first_not_of(' ')));
    }
  }
  return lines;
}

class ReadmeLibrary : public magcal::testing::ScratchFolderTest {
 protected:
  ReadmeLibrary() : ScratchFolderTest("readme_library") {}
};

TEST_F(ReadmeLibrary, TheExampleIsThisFilesCode) {
  const std::vector<std::string> readme = ReadmeBlock();
  ASSERT_GE(readme.size(), 10u) << "no cpp block under '## The library' in README.md";
  std::istringstream source(magcal::testing::Slurp(std::string(MAGCAL_SOURCE_DIR) +
                                                   "/tests/readme_library_test.cc"));
  std::size_t next = 0;
  bool inside = false;
  for (std::string line; std::getline(source, line) && next < readme.size();) {
    if (line == "// README-BEGIN") inside = true;
    if (line == "// README-END") break;
    const std::size_t start = line.find_first_not_of(' ');
    if (inside && start != std::string::npos && line.substr(start) == readme[next])
      ++next;
  }
  ASSERT_EQ(next, readme.size())
      << "README.md's line not in this file's example: " << readme[next];
}

TEST_F(ReadmeLibrary, TheExampleRuns) {
  magcal::SimulationOptions simulation;
  simulation.truth = magcal::thesis_truth();
  simulation.samples = 2000;
  const magcal::Simulation data = magcal::simulate(simulation);
  std::ostringstream csv;
  csv << "mag_x_uT,mag_y_uT,mag_z_uT\n";
  for (Eigen::Index i = 0; i < data.raw.cols(); ++i) {
    csv << data.raw(0, i) << ',' << data.raw(1, i) << ',' << data.raw(2, i) << '\n';
  }
  magcal::testing::Spit(Path("data.csv"), csv.str());
  const std::filesystem::path before = std::filesystem::current_path();
  std::filesystem::current_path(dir_);
  ReadmeExample(data.raw.col(0));
  std::filesystem::current_path(before);
  EXPECT_TRUE(std::filesystem::exists(Path("cal.json")));
}

}  // namespace
