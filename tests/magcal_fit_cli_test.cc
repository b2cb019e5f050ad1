// Runs the magcal_fit binary (MAGCAL_FIT_PATH) as a user would: exit codes, stdout,
// stderr, files written. Also keeps docs/magcal_fit.md's "Bad inputs" table true.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <regex>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include "magcal/json.h"
#include "magcal/simulate.h"
#include "support/files.h"

namespace magcal {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

struct RunResult {
  int exit_code = -1;
  std::string out;
  std::string err;
};

using testing::Slurp;
using testing::Spit;

std::string Quote(const std::string& arg) {
  std::string q = "'";
  for (char c : arg) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

class MagcalFitTest : public testing::ScratchFolderTest {
 protected:
  MagcalFitTest() : ScratchFolderTest("magcal_fit_cli") {}

  // Runs magcal_fit with args (each quoted) and optional stdin file.
  RunResult Run(const std::vector<std::string>& args,
                const std::string& stdin_path = "") {
    std::string command = Quote(MAGCAL_FIT_PATH);
    for (const auto& a : args) command += " " + Quote(a);
    command +=
        " >" + Quote(Path("stdout").string()) + " 2>" + Quote(Path("stderr").string());
    command += " <" + Quote(stdin_path.empty() ? "/dev/null" : stdin_path);
    const int status = std::system(command.c_str());
    RunResult r;
    r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    r.out = Slurp(Path("stdout"));
    r.err = Slurp(Path("stderr"));
    return r;
  }
};

// A clean, fittable log: 600 directions spread by a Fibonacci lattice over the sphere,
// field 50, offset (20, -10, 5), a rotated soft-iron distortion, Gaussian noise 0.2
// (fixed seed), written with 4 decimals under a MagX,MagY,MagZ header.
std::string GoodLog(int samples = 600) {
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0.0, 0.2);
  const Eigen::Matrix3d rotation =
      Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  const Eigen::Matrix3d distortion =
      rotation * Eigen::Vector3d(1.1, 0.95, 0.9).asDiagonal() * rotation.transpose();
  const Eigen::Vector3d offset(20, -10, 5);
  std::string text = "MagX,MagY,MagZ\n";
  const double golden = M_PI * (3.0 - std::sqrt(5.0));
  for (int i = 0; i < samples; ++i) {
    const double z = 1.0 - 2.0 * (i + 0.5) / samples;
    const double r = std::sqrt(1.0 - z * z);
    const Eigen::Vector3d d(r * std::cos(golden * i), r * std::sin(golden * i), z);
    const Eigen::Vector3d m = offset + distortion * (50.0 * d) +
                              Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    char line[96];
    std::snprintf(line, sizeof line, "%.4f,%.4f,%.4f\n", m.x(), m.y(), m.z());
    text += line;
  }
  return text;
}

// ---------------------------------------------------------------- normal use

TEST_F(MagcalFitTest, FitsAndPrintsAReport) {
  Spit(Path("good.csv"), GoodLog());
  const RunResult r = Run({Path("good.csv").string()});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.err, "");
  EXPECT_THAT(r.out, HasSubstr("samples:        600 used, 0 skipped"));
  EXPECT_THAT(r.out, HasSubstr("offset b:"));
  EXPECT_THAT(r.out, HasSubstr("soft-iron W:"));
  EXPECT_THAT(r.out, HasSubstr("field strength:"));
  EXPECT_THAT(r.out, HasSubstr("RMS |h|-field:  before"));
  // The model nobody asked for is the default one, and the report says so.
  EXPECT_THAT(r.out, HasSubstr("model:          symmetric (default)\n"));
  const RunResult asked = Run({Path("good.csv").string(), "--model", "symmetric"});
  EXPECT_THAT(asked.out, HasSubstr("model:          symmetric (requested)\n"));
}

TEST_F(MagcalFitTest, JsonOutputIsValidAndRecoversTheOffset) {
  Spit(Path("good.csv"), GoodLog());
  const RunResult r = Run({Path("good.csv").string(), "--format", "json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  Calibration c;
  std::string error;
  ASSERT_TRUE(calibration_from_json(r.out, &c, &error)) << error << "\n" << r.out;
  // Offset error of a sphere-like fit ~ sigma * sqrt(3 / N) per axis = 0.2 * 0.07 =
  // 0.014 (times the distortion's 1.1 at most); 0.15 is 10 sigma.
  EXPECT_LT((c.offset - Eigen::Vector3d(20, -10, 5)).norm(), 0.15);
  EXPECT_THAT(r.out, HasSubstr("\"fit\""));
  EXPECT_THAT(r.out, HasSubstr("\"input\""));
}

TEST_F(MagcalFitTest, OutputFileRoundTrips) {
  Spit(Path("good.csv"), GoodLog());
  const std::string out = Path("cal.json").string();
  RunResult r = Run({Path("good.csv").string(), "-o", out, "--format", "json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // -o writes exactly what --format json prints.
  EXPECT_EQ(Slurp(out), r.out);
  Calibration loaded;
  std::string error;
  ASSERT_TRUE(load_calibration(out, &loaded, &error)) << error;
  // to_json -> calibration_from_json gives the same calibration, bit for bit.
  Calibration again;
  ASSERT_TRUE(calibration_from_json(to_json(loaded), &again, &error)) << error;
  EXPECT_EQ(again.offset, loaded.offset);
  EXPECT_EQ(again.soft_iron, loaded.soft_iron);
  EXPECT_EQ(again.field_strength, loaded.field_strength);
}

TEST_F(MagcalFitTest, NeverOverwritesWithoutForce) {
  Spit(Path("good.csv"), GoodLog());
  const std::string out = Path("cal.json").string();
  Spit(out, "precious");
  RunResult r = Run({Path("good.csv").string(), "-o", out});
  EXPECT_EQ(r.exit_code, 5);  // an output exists (docs/exit_codes.md)
  EXPECT_THAT(r.err, HasSubstr("exists; use --force"));
  EXPECT_EQ(Slurp(out), "precious");
  r = Run({Path("good.csv").string(), "-o", out, "--force"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  Calibration c;
  std::string error;
  EXPECT_TRUE(load_calibration(out, &c, &error)) << error;
  // No temporary file is left behind.
  int files = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir_)) ++files;
  EXPECT_EQ(files, 4);  // good.csv, cal.json, stdout, stderr
}

TEST_F(MagcalFitTest, NoFileWrittenWhenTheFitFails) {
  Spit(Path("flat.csv"),
       "1,2,0\n3,4,0\n5,1,0\n2,2,0\n7,3,0\n1,9,0\n4,4,0\n8,1,0\n9,9,0\n"
       "3,7,0\n6,2,0\n");
  const std::string out = Path("cal.json").string();
  const RunResult r = Run({Path("flat.csv").string(), "-o", out});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_FALSE(fs::exists(out));
}

TEST_F(MagcalFitTest, ReadsStdin) {
  Spit(Path("good.csv"), GoodLog());
  const RunResult r = Run({"-"}, Path("good.csv").string());
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("<stdin>"));
}

TEST_F(MagcalFitTest, FieldGivesUnits) {
  Spit(Path("good.csv"), GoodLog());
  const RunResult r =
      Run({Path("good.csv").string(), "--field", "48.5uT", "--format", "json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  Calibration c;
  std::string error;
  ASSERT_TRUE(calibration_from_json(r.out, &c, &error)) << error;
  EXPECT_EQ(c.field_strength, 48.5);
  EXPECT_EQ(c.field_units, "uT");
}

TEST_F(MagcalFitTest, ColumnsAndMaxSamples) {
  std::string log = GoodLog();
  // Prefix each line with a counter: "n,x,y,z", header "n,a,b,c".
  std::istringstream in(log);
  std::string line, wide;
  int n = 0;
  while (std::getline(in, line)) {
    wide += (n == 0 ? std::string("n,a,b,c") : std::to_string(n) + "," + line) + "\n";
    ++n;
  }
  Spit(Path("wide.csv"), wide);
  RunResult r =
      Run({Path("wide.csv").string(), "--columns", "a,b,c", "--max-samples", "200"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("200 used"));
  EXPECT_THAT(r.out, HasSubstr("600 read (subsampled"));
  EXPECT_THAT(r.err, HasSubstr("kept 200 of 600 samples"));
  r = Run({Path("wide.csv").string(), "--columns", "2,3,4"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
}

TEST_F(MagcalFitTest, VersionAndHelp) {
  RunResult r = Run({"--version"});
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_THAT(r.out, HasSubstr("magcal_fit 0."));
  r = Run({"--help"});
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_THAT(r.out, HasSubstr("--max-heading-error"));
  EXPECT_THAT(r.out, HasSubstr("Exit codes"));
  // The header --format c-header follows is the public one.
  EXPECT_THAT(r.out, HasSubstr("magcal/export.h"));
  EXPECT_THAT(r.out, ::testing::Not(HasSubstr("exports.h")));
}

TEST_F(MagcalFitTest, BadUsageExitsThree) {
  Spit(Path("good.csv"), GoodLog(50));
  const std::string good = Path("good.csv").string();
  for (const std::vector<std::string>& args :
       std::vector<std::vector<std::string>>{{},
                                             {good, "--no-such-flag"},
                                             {good, "--format", "xml"},
                                             {good, "--model", "cube"},
                                             {good, "--loss", "l3"},
                                             {good, "--weighting", "heavy"},
                                             {good, "--attitudes", "sideways"},
                                             {good, "--columns", "1,2"},
                                             {good, "--columns", "a,2,3"},
                                             {good, "--field", "-5"},
                                             {good, "--field", "abc"},
                                             {good, "--max-heading-error", "0"},
                                             {good, "--gyro-pair-seconds", "0"},
                                             {good, "--gyro-pair-seconds", "x"},
                                             {good, "--max-gyro-shift", "-1"},
                                             {good, "--max-gyro-delay-ms", "0"},
                                             {good, "--max-samples", "-1"},
                                             {good, "--max-samples", "3"},
                                             {good, good}}) {
    const RunResult r = Run(args);
    std::string joined;
    for (const auto& a : args) joined += a + " ";
    EXPECT_EQ(r.exit_code, 3) << joined << "\n" << r.err;
    EXPECT_THAT(r.err, HasSubstr("magcal_fit: ")) << joined;
    EXPECT_EQ(r.out, "") << joined;
  }
}

// Option errors name the flag the user typed, not the C++ field behind it.
TEST_F(MagcalFitTest, OptionErrorsNameTheFlag) {
  Spit(Path("good.csv"), GoodLog(50));
  for (const auto& [flag, value, field] :
       {std::tuple{"--max-heading-error", "-1", "max_heading_error_deg"},
        std::tuple{"--field", "1e30", "field_strength"},
        std::tuple{"--max-samples", "3", "max_samples"},
        std::tuple{"--max-gyro-delay-ms", "-5", "max_delay_s"},
        std::tuple{"--gyro-pair-seconds", "0", "pair_seconds"},
        std::tuple{"--gyro-pair-seconds", "-1", "pair_seconds"},
        std::tuple{"--gyro-pair-seconds", "inf", "pair_seconds"},
        std::tuple{"--gyro-pair-seconds", "nan", "pair_seconds"},
        std::tuple{"--max-gyro-shift", "0", "max_shift_ratio"},
        std::tuple{"--max-gyro-shift", "-2", "max_shift_ratio"},
        std::tuple{"--max-gyro-shift", "nan", "max_shift_ratio"}}) {
    const RunResult r = Run({Path("good.csv").string(), flag, value});
    EXPECT_EQ(r.exit_code, 3) << flag << "\n" << r.err;
    EXPECT_THAT(r.err, HasSubstr(std::string("magcal_fit: ") + flag)) << r.err;
    EXPECT_THAT(r.err, ::testing::Not(HasSubstr(field))) << r.err;
  }
}

// A struggling refinement makes Ceres warn through glog; magcal_fit's stderr holds its
// own sentences only (tests/solver_logging_test.cc shows these samples make Ceres warn).
TEST_F(MagcalFitTest, NoSolverLinesOnStderr) {
  Spit(Path("cap.csv"),
       "x,y,z\n-0.202553033,-0.597729194,50.001117\n-0.174683907,-0.00952432519,"
       "50.0660716\n0.85694413,-0.313260255,50.2044686\n0.184028085,-0.928566552,"
       "49.795693\n0.119917804,-0.838734293,50.0648118\n-0.98061428,1.68164491,"
       "50.1985565\n1.30175713,1.10290506,50.0034217\n-1.51255283,-0.547465229,"
       "50.0250683\n-0.260231932,0.663134985,50.1586977\n-4.40758265,-2.25985509,"
       "49.6754916\n");
  const RunResult r =
      Run({Path("cap.csv").string(), "--model", "sphere", "--loss", "cauchy"});
  EXPECT_EQ(r.exit_code, 2) << r.err;
  std::istringstream lines(r.err);
  for (std::string line; std::getline(lines, line);) {
    EXPECT_EQ(line.rfind("magcal_fit: ", 0), 0u) << "not magcal_fit's: " << line;
  }
}

// -o, --plot and the input must be three files: with --force, one would silently replace
// another (the JSON by the SVG, or the recording by the calibration).
TEST_F(MagcalFitTest, RefusesOutputsThatNameTheSameFile) {
  const std::string log = GoodLog();
  Spit(Path("good.csv"), log);
  const std::string good = Path("good.csv").string();
  const std::string out = Path("out").string();
  const std::string same_out = (Path(".") / "out").string();  // another spelling
  for (const std::vector<std::string>& args : std::vector<std::vector<std::string>>{
           {good, "-o", out, "--plot", out, "--force"},
           {good, "-o", out, "--plot", same_out, "--force"},
           {good, "-o", good, "--force"},
           {good, "--plot", good, "--force"}}) {
    const RunResult r = Run(args);
    EXPECT_EQ(r.exit_code, 3) << args[2] << " " << args[3] << "\n" << r.err;
    EXPECT_THAT(r.err, HasSubstr("the same file")) << r.err;
    // The message says what to change; --help would not add anything.
    EXPECT_THAT(r.err, ::testing::Not(HasSubstr("--help"))) << r.err;
    EXPECT_FALSE(fs::exists(out));
    EXPECT_EQ(Slurp(good), log);
  }
}

// A failure at any output writes none of them: no ok.json next to a missing SVG.
TEST_F(MagcalFitTest, AFailedOutputWritesNothing) {
  Spit(Path("good.csv"), GoodLog());
  const RunResult r = Run({Path("good.csv").string(), "-o", Path("ok.json").string(),
                           "--plot", Path("missing/x.svg").string()});
  EXPECT_EQ(r.exit_code, 5) << r.err;  // an output cannot be written
  EXPECT_THAT(r.err, HasSubstr("missing/x.svg")) << r.err;
  EXPECT_FALSE(fs::exists(Path("ok.json")));
  EXPECT_EQ(r.out, "");
  EXPECT_EQ(std::distance(fs::directory_iterator(dir_), fs::directory_iterator()), 3)
      << "only good.csv, stdout and stderr: no temporary file left";
}

// GoodLog with data lines replaced: by a reading 30 % off the field (k-th data line is
// file line k + 2).
std::string WithOutliers(const std::vector<int>& data_lines) {
  std::string text = GoodLog();
  for (int k : data_lines) {
    std::size_t at = 0;
    for (int i = 0; i < k + 1; ++i) at = text.find('\n', at) + 1;
    const std::size_t end = text.find('\n', at);
    text.replace(at, end - at, "85.0,-10.0,5.0");  // |m - b| = 65, field about 50
  }
  return text;
}

// Issue 3: the user gets the outliers' count and where they are (input lines), in the
// JSON and in --verbose.
TEST_F(MagcalFitTest, OutlierLinesReachJsonAndVerbose) {
  Spit(Path("outliers.csv"), WithOutliers({100, 200, 300}));
  const RunResult json = Run({Path("outliers.csv").string(), "--format", "json"});
  ASSERT_EQ(json.exit_code, 0) << json.err;
  EXPECT_THAT(json.out,
              HasSubstr("\"outliers\": 3,\n    \"outlier_lines\": [102, 202, 302]"));
  EXPECT_THAT(json.out, HasSubstr("\"saturated\": 0,\n    \"saturated_lines\": []"));
  const RunResult text = Run({Path("outliers.csv").string(), "--verbose"});
  ASSERT_EQ(text.exit_code, 0) << text.err;
  EXPECT_THAT(text.out, HasSubstr("outlier lines:  102, 202, 302\n"));

  // 30 outliers: the text lists the first 20 and says how many more.
  std::vector<int> many;
  for (int k = 0; k < 30; ++k) many.push_back(10 + 19 * k);
  Spit(Path("many.csv"), WithOutliers(many));
  const RunResult capped = Run({Path("many.csv").string(), "--verbose"});
  ASSERT_EQ(capped.exit_code, 0) << capped.err;
  EXPECT_THAT(capped.out, HasSubstr("outlier lines:  12, 31, "));
  EXPECT_THAT(capped.out, HasSubstr(", 373 and 10 more\n"));
}

// Readings clipped at the sensor's range: JSON and --verbose give exactly the input lines
// of the clipped samples.
TEST_F(MagcalFitTest, SaturatedLinesReachJsonAndVerbose) {
  // GoodLog with x clipped at 60 (its x spans about 20 +- 55).
  std::istringstream good(GoodLog());
  std::string line, log, expected;
  std::getline(good, line);
  log = line + "\n";
  int clipped = 0;
  for (int number = 2; std::getline(good, line); ++number) {
    if (std::stod(line.substr(0, line.find(','))) > 60.0) {
      line = "60.0000" + line.substr(line.find(','));
      expected += (clipped++ == 0 ? "" : ", ") + std::to_string(number);
    }
    log += line + "\n";
  }
  ASSERT_GT(clipped, 20);
  Spit(Path("clipped.csv"), log);
  const RunResult json = Run({Path("clipped.csv").string(), "--format", "json"});
  ASSERT_EQ(json.exit_code, 0) << json.err;
  EXPECT_THAT(json.out, HasSubstr("\"saturated\": " + std::to_string(clipped) +
                                  ",\n    \"saturated_lines\": [" + expected + "]"));
  const RunResult text = Run({Path("clipped.csv").string(), "--verbose"});
  ASSERT_EQ(text.exit_code, 0) << text.err;
  EXPECT_THAT(text.out, HasSubstr("saturated lines: " + expected.substr(0, 10)));
  EXPECT_THAT(text.out, HasSubstr(" and " + std::to_string(clipped - 20) + " more\n"));
}

// ---------------------------------------------------------------- sensors and columns

// GoodLog() with a time column (100 Hz, "t_s") and, when `inertial`, accelerometer and
// gyroscope columns before the magnetometer's.
std::string TimedLog(bool inertial, const std::string& mag_names = "MagX,MagY,MagZ") {
  std::istringstream in(GoodLog());
  std::string line, text;
  std::getline(in, line);  // GoodLog's header
  text = std::string("t_s,") +
         (inertial ? "acc_x_mps2,acc_y_mps2,acc_z_mps2,gyr_x_radps,"
                     "gyr_y_radps,gyr_z_radps,"
                   : "") +
         mag_names + "\n";
  for (int i = 0; std::getline(in, line); ++i) {
    text += std::to_string(0.01 * i) + "," +
            (inertial ? "0.1,0.2,9.8,0.01,0.02,0.03," : "") + line + "\n";
  }
  return text;
}

TEST_F(MagcalFitTest, AccelerometerAndGyroscopeColumnsAreNamedInTheReport) {
  Spit(Path("imu.csv"), TimedLog(true));
  RunResult r = Run({Path("imu.csv").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("columns MagX,MagY,MagZ (8,9,10); time column 1; "
                               "accelerometer acc_x_mps2,acc_y_mps2,acc_z_mps2 (2,3,4) "
                               "m/s^2; gyroscope gyr_x_radps,gyr_y_radps,gyr_z_radps "
                               "(5,6,7) rad/s"));
  r = Run({Path("imu.csv").string(), "--format", "json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("\"sensor\": \"accelerometer\""));
  EXPECT_THAT(r.out, HasSubstr("\"names\": [\"gyr_x_radps\", \"gyr_y_radps\", "
                               "\"gyr_z_radps\"]"));
  // Chosen by flag, by name or by index.
  r = Run({Path("imu.csv").string(), "--accel-columns", "2,3,4", "--gyro-columns",
           "gyr_x_radps,gyr_y_radps,gyr_z_radps"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("accelerometer acc_x_mps2,acc_y_mps2,acc_z_mps2 (2,3,4)"));
  for (const auto& [flag, value] :
       {std::pair{"--accel-columns", "1,2"}, std::pair{"--gyro-columns", "a,2,3"}}) {
    r = Run({Path("imu.csv").string(), flag, value});
    EXPECT_EQ(r.exit_code, 3) << flag;
    EXPECT_THAT(r.err, HasSubstr(std::string("magcal_fit: ") + flag + ":")) << r.err;
  }
  r = Run({Path("imu.csv").string(), "--accel-columns", "ax,ay,az"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("accel_columns ax,ay,az not found in the header"));
}

// A level log with acc_* and gyr_* columns: a vehicle turning in place with tilts
// within +-25 deg (the simulator's level-vehicle trajectory, the sensor at the centre of
// rotation) and a 2 deg misalignment between the magnetometer and the accelerometer.
std::string LevelImuLog() {
  SimulationOptions options;
  options.truth = make_distortion(Eigen::Vector3d(12.0, -30.0, 45.0),
                                  Eigen::Vector3d(1.15, 0.92, 0.85),
                                  Eigen::Vector3d(0.3, -0.2, 0.5), 50.0);
  options.trajectory = Trajectory::kLevelVehicle;
  options.samples = 6000;
  options.max_tilt_deg = 25.0;
  options.inertial = true;
  options.vehicle_speed_mps = 0.0;
  options.lever_arm_m = Eigen::Vector3d::Zero();
  options.body_R_mag =
      Eigen::AngleAxisd(0.035, Eigen::Vector3d(1, -1, 2).normalized()).toRotationMatrix();
  const Simulation sim = simulate(options);
  std::string text =
      "t_s,mag_x_uT,mag_y_uT,mag_z_uT,acc_x_mps2,acc_y_mps2,acc_z_mps2,gyr_x_radps,"
      "gyr_y_radps,gyr_z_radps\n";
  for (Eigen::Index i = 0; i < sim.raw.cols(); ++i) {
    char line[256];
    std::snprintf(
        line, sizeof line, "%.3f,%.4f,%.4f,%.4f,%.5f,%.5f,%.5f,%.6f,%.6f,%.6f\n",
        sim.time_s[static_cast<std::size_t>(i)], sim.raw(0, i), sim.raw(1, i),
        sim.raw(2, i), sim.accel_mps2(0, i), sim.accel_mps2(1, i), sim.accel_mps2(2, i),
        sim.gyro_radps(0, i), sim.gyro_radps(1, i), sim.gyro_radps(2, i));
    text += line;
  }
  return text;
}

// Issue 13: magcal_fit with no flags on a log with acc_* columns uses them and says so;
// --no-accel turns them off.
TEST_F(MagcalFitTest, UsesTheAccelerometerColumnsAndSaysSo) {
  Spit(Path("level.csv"), LevelImuLog());
  RunResult r = Run({Path("level.csv").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err << r.out;
  EXPECT_THAT(r.out, HasSubstr("accelerometer:  used for the calibration (joint fit of "
                               "the magnitude and the dip: ok,"));
  EXPECT_THAT(r.out, HasSubstr("misalignment 2 deg")) << r.out;
  r = Run({Path("level.csv").string(), "-v"});
  EXPECT_THAT(r.out, HasSubstr("accelerometer-aided fit: ok,")) << r.out;
  r = Run({Path("level.csv").string(), "--format", "json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("\"format\": \"magcal-calibration/2\""));
  EXPECT_THAT(r.out, HasSubstr("\"alignment\": "));
  EXPECT_THAT(r.out, HasSubstr("\"used\": true"));
  r = Run({Path("level.csv").string(), "--no-accel"});
  EXPECT_THAT(r.out, ::testing::Not(HasSubstr("accelerometer:  used"))) << r.out;
  r = Run({Path("level.csv").string(), "--no-accel", "--format", "json"});
  EXPECT_THAT(r.out, ::testing::Not(HasSubstr("\"alignment\": "))) << r.out;
  EXPECT_THAT(r.out, HasSubstr("\"attempted\": false")) << r.out;
}

// The gyroscope-aided fit runs on a log with a gyroscope and a time column unless
// --no-gyro; the text report has a "gyroscope:" line exactly when the JSON's
// fit.gyroscope says it was attempted, and --apply refuses the fit's gyroscope flags.
TEST_F(MagcalFitTest, NoGyroTurnsTheGyroscopeAidedFitOff) {
  Spit(Path("imu.csv"), TimedLog(true));
  const std::string imu = Path("imu.csv").string();
  for (const std::vector<std::string>& flags : std::vector<std::vector<std::string>>{
           {}, {"--no-gyro"}, {"--gyro-pair-seconds", "0.5", "--max-gyro-shift", "5"}}) {
    std::vector<std::string> args = {imu};
    args.insert(args.end(), flags.begin(), flags.end());
    const RunResult text = Run(args);
    ASSERT_EQ(text.exit_code, 0) << text.err;
    args.insert(args.end(), {"--format", "json"});
    const RunResult json = Run(args);
    ASSERT_EQ(json.exit_code, 0) << json.err;
    const nlohmann::json gyroscope = nlohmann::json::parse(json.out)["fit"]["gyroscope"];
    ASSERT_TRUE(gyroscope.is_object()) << json.out;
    const bool attempted = gyroscope["attempted"].get<bool>();
    if (!flags.empty() && flags[0] == "--no-gyro") {
      EXPECT_FALSE(attempted) << gyroscope.dump(2);
    }
    EXPECT_EQ(text.out.find("\ngyroscope:      ") != std::string::npos, attempted)
        << text.out;
  }
  for (const char* flag : {"--no-gyro", "--gyro-pair-seconds", "--max-gyro-shift"}) {
    std::vector<std::string> args = {"--apply", "cal.json", imu, flag};
    if (std::string(flag) != "--no-gyro") args.push_back("2");
    const RunResult r = Run(args);
    EXPECT_EQ(r.exit_code, 3) << flag;
    EXPECT_THAT(r.err, HasSubstr(std::string("drop ") + flag)) << r.err;
  }
}

TEST_F(MagcalFitTest, AccelerometerFileMergedByTime) {
  Spit(Path("mag.csv"), TimedLog(false));
  // 200 Hz from 0.5 s to 3 s under a magnetometer at 100 Hz from 0 to 5.99 s: the first
  // 50 and the last 299 magnetometer samples have none.
  std::string accel = "time_ms,ax,ay,az\n";
  for (int i = 0; i <= 500; ++i) accel += std::to_string(500 + 5 * i) + ",0,0,1\n";
  Spit(Path("accel.csv"), accel);
  RunResult r = Run({Path("mag.csv").string(), "--accel", Path("accel.csv").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("accel file:     " + Path("accel.csv").string() +
                               ": comma separated; header on line 1; accelerometer "
                               "ax,ay,az (2,3,4); time column 1; 251 of 600 magnetometer "
                               "samples matched by time"));
  EXPECT_THAT(r.err,
              HasSubstr("warning: no accelerometer value (NaN) for 349 of 600 "
                        "magnetometer samples: 50 before its first time, 299 after "
                        "its last"));
  r = Run({Path("mag.csv").string(), "--accel", Path("accel.csv").string(), "--format",
           "json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("\"accel_file\": {"));
  EXPECT_THAT(r.out, HasSubstr("\"matched\": 251"));
  // -v lists the accelerometer file's skipped lines.
  Spit(Path("accel.csv"), accel + "2.5,0,0,1\n");  // 2.5 ms: before the others
  r = Run({Path("mag.csv").string(), "--accel", Path("accel.csv").string(), "-v"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out,
              HasSubstr("skipped accel file line 503: time 0.0025 s is before the 3 "
                        "s of line 502\n"));
  // Both logs need a time column; the accelerometer file must be there.
  Spit(Path("untimed.csv"), GoodLog());
  r = Run({Path("untimed.csv").string(), "--accel", Path("accel.csv").string()});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("no time column (t, time, t_s, time_ms...) in the "
                               "magnetometer log"));
  r = Run({Path("mag.csv").string(), "--accel", Path("missing.csv").string()});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("cannot open accelerometer file"));
  r = Run({Path("mag.csv").string(), "--accel", "-"});
  EXPECT_EQ(r.exit_code, 3);
  EXPECT_THAT(r.err, HasSubstr("magcal_fit: --accel: standard input"));
  // --apply calibrates the magnetometer alone.
  r = Run({Path("mag.csv").string(), "--apply", Path("cal.json").string(), "--accel",
           Path("accel.csv").string()});
  EXPECT_EQ(r.exit_code, 3);
  EXPECT_THAT(r.err, HasSubstr("--apply calibrates the magnetometer only"));
}

TEST_F(MagcalFitTest, TwoMagnetometersAreNamedAlways) {
  // The second magnetometer (columns 5..7) is a copy of the first.
  std::istringstream in(TimedLog(false));
  std::string line, text;
  std::getline(in, line);
  text = "t_s,mag1_x,mag1_y,mag1_z,mag2_x,mag2_y,mag2_z\n";
  while (std::getline(in, line)) text += line + line.substr(line.find(',')) + "\n";
  Spit(Path("two.csv"), text);
  RunResult r = Run({Path("two.csv").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("warning: the header names another magnetometer, "
                               "mag2_x,mag2_y,mag2_z (5,6,7), not read: choose it with "
                               "--columns 5,6,7"));
  EXPECT_THAT(r.out,
              HasSubstr("not used:       magnetometer mag2_x,mag2_y,mag2_z (5,6,7)"));
  r = Run({Path("two.csv").string(), "--format", "json"});
  EXPECT_THAT(r.out, HasSubstr("\"used\": false"));
  // A refusal names them too, on a line of its own after the reason.
  r = Run({Path("two.csv").string(), "--max-heading-error", "0.000001"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err,
              HasSubstr(": columns: magnetometer mag1_x,mag1_y,mag1_z (2,3,4); not "
                        "used: magnetometer mag2_x,mag2_y,mag2_z (5,6,7)\n"));
}

TEST_F(MagcalFitTest, LogsWithoutAMagnetometerSaySo) {
  std::string accel = "t_s,acc_x_g,acc_y_g,acc_z_g,gyr_x_dps,gyr_y_dps,gyr_z_dps\n";
  for (int i = 0; i < 50; ++i) accel += std::to_string(0.01 * i) + ",0,0,1,1,2,3\n";
  Spit(Path("accel.csv"), accel);
  const RunResult r = Run({Path("accel.csv").string()});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("no magnetometer columns: found accelerometer "
                               "acc_x_g,acc_y_g,acc_z_g (2,3,4) and gyroscope "
                               "gyr_x_dps,gyr_y_dps,gyr_z_dps (5,6,7)"));
  EXPECT_THAT(r.err, ::testing::Not(HasSubstr("--columns 5,6,7")));
}

// BROAD's IMU export with no flags: mag_*, acc_*, gyr_* (issue 13's "says so").
TEST_F(MagcalFitTest, BroadImuFileReadsWithNoFlags) {
  const fs::path path = fs::path(MAGCAL_REAL_DATA_DIR) /
                        "broad_trial02/02_undisturbed_slow_rotation_B_imu_dec4.csv";
  if (!fs::exists(path)) GTEST_SKIP() << path << " absent";
  const RunResult r = Run({path.string()});
  EXPECT_EQ(r.err, "");
  EXPECT_THAT(r.out,
              HasSubstr("columns mag_x_uT,mag_y_uT,mag_z_uT (8,9,10); time column "
                        "1; units uT; accelerometer acc_x_mps2,acc_y_mps2,acc_z_mps2 "
                        "(2,3,4) m/s^2; gyroscope gyr_x_radps,gyr_y_radps,"
                        "gyr_z_radps (5,6,7) rad/s"));
}

// ------------------------------------------------- docs/magcal_fit.md "Bad inputs"

struct BadInput {
  std::string name;                           // first column of the table's row
  std::function<void(const fs::path&)> make;  // writes the input file
  std::vector<std::string> extra_args;        // after the input path
};

std::string Lines(int n, const std::string& line) {
  std::string text;
  for (int i = 0; i < n; ++i) text += line;
  return text;
}

// Each number of a log with `exponent` appended ("e-25": 1e-24-sized readings).
std::string Scaled(const std::string& log, const std::string& exponent) {
  std::string t;
  bool header = true;
  for (char ch : log) {
    if (!header && (ch == ',' || ch == '\n')) t += exponent;
    if (ch == '\n') header = false;
    t += ch;
  }
  return t;
}

std::vector<BadInput> BadInputs() {
  auto write = [](std::string text) {
    return [text](const fs::path& p) { Spit(p, text); };
  };
  const std::string good = GoodLog();
  // A good log with one line replaced by `bad` (the 5th data line, line 6 of the file).
  auto one_bad = [good](const std::string& bad) {
    std::string text = good;
    std::size_t at = 0;
    for (int i = 0; i < 5; ++i) at = text.find('\n', at) + 1;
    const std::size_t end = text.find('\n', at);
    return text.replace(at, end - at, bad);
  };
  std::vector<BadInput> cases = {
      {"missing file", [](const fs::path&) {}, {}},
      {"a directory", [](const fs::path& p) { fs::create_directory(p); }, {}},
      {"empty file", write(""), {}},
      {"only comments and blank lines", write("# nothing logged\n\n"), {}},
      {"header only", write("mag_x,mag_y,mag_z\n"), {}},
      {"text, no numbers", write("hello\nworld\n"), {}},
      {"binary garbage (a PNG)",
       write(std::string("\x89PNG\r\n\x1a\n\0\0\0\rIHDR", 16)),
       {}},
      {"UTF-16 file", write(std::string("\xff\xfem\0x\0,\0m\0y\0", 12)), {}},
      {"every value NaN", write("mx,my,mz\n" + Lines(20, "nan,nan,nan\n")), {}},
      {"only 2 fields per line", write(Lines(20, "1.5,2.5\n")), {}},
      {"9 columns, no header", write(Lines(20, "1,2,3,4,5,6,7,8,9\n")), {}},
      {"x,y,z,temperature, no header",
       write("10.35,-2.10,-112.80,21.5\n10.20,-0.60,-112.80,21.5\n"),
       {}},
      {"a 5000-field line alone", write(Lines(4999, "1,") + "1\n"), {}},
      {"--columns not in header", write(good), {"--columns", "bx,by,bz"}},
      {"accelerometer and gyroscope, no magnetometer",
       write("t_s,acc_x_g,acc_y_g,acc_z_g,gyr_x_dps,gyr_y_dps,gyr_z_dps\n" +
             Lines(20, "0.1,0,0,1,1,2,3\n")),
       {}},
      {"3 columns, no header, an accelerometer's 1 g",
       [](const fs::path& p) {
         // 300 directions over the sphere times 9.80665 (m/s^2), 4 decimals.
         const double golden = M_PI * (3.0 - std::sqrt(5.0));
         std::string t;
         for (int i = 0; i < 300; ++i) {
           const double z = 1.0 - 2.0 * (i + 0.5) / 300;
           const double r = std::sqrt(1.0 - z * z);
           char line[96];
           std::snprintf(line, sizeof line, "%.4f,%.4f,%.4f\n",
                         9.80665 * r * std::cos(golden * i),
                         9.80665 * r * std::sin(golden * i), 9.80665 * z);
           t += line;
         }
         Spit(p, t);
       },
       {}},
      {"--accel, the input has no time column", write(good), {"--accel", "INPUT"}},
      {"one NaN line", write(one_bad("1.0,nan,2.0")), {}},
      {"one NaN line, --strict", write(one_bad("1.0,nan,2.0")), {"--strict"}},
      {"accelerometer values `nan`, `1e308`, `abc` on three lines",
       [](const fs::path& p) {
         // The good log with an accelerometer at rest, three of its values unusable.
         std::istringstream lines(GoodLog());
         std::string line, t;
         std::getline(lines, line);
         t = line + ",acc_x,acc_y,acc_z\n";
         const char* bad[] = {",nan,0,9.8", ",0,1e308,9.8", ",0,0,abc"};
         for (int i = 0; std::getline(lines, line); ++i) {
           t += line + (i >= 4 && i < 7 ? bad[i - 4] : ",0,0,9.8") + "\n";
         }
         Spit(p, t);
       },
       {}},
      {"a 1e308 value", write(one_bad("1e308,2.0,3.0")), {}},
      {"ragged line (2 fields)", write(one_bad("1.0,2.0")), {}},
      {"ragged line, --strict", write(one_bad("1.0,2.0")), {"--strict"}},
      {"2 MiB line", write(one_bad(std::string(2u << 20, '7'))), {}},
      {"2 MiB line, --strict", write(one_bad(std::string(2u << 20, '7'))), {"--strict"}},
      {"--max-samples 9223372036854775807",
       write(good),
       {"--max-samples", "9223372036854775807"}},
      {"5 samples", write("mx,my,mz\n1,2,3\n4,5,6\n7,8,9\n1,5,9\n2,4,8\n"), {}},
      {"static noise only",
       [](const fs::path& p) {
         // The sensor lay still: 200 samples of noise (sigma 0.3, fixed seed) about one
         // field vector.
         std::mt19937 rng(9);
         std::normal_distribution<double> noise(0.0, 0.3);
         std::string t = "mx,my,mz\n";
         for (int i = 0; i < 200; ++i) {
           t += std::to_string(10 + noise(rng)) + "," + std::to_string(20 + noise(rng)) +
                "," + std::to_string(30 + noise(rng)) + "\n";
         }
         Spit(p, t);
       },
       {}},
      {"identical samples", write("mx,my,mz\n" + Lines(50, "10,20,30\n")), {}},
      {"one 1e8 value (no field reading)", write(one_bad("1e8,2.0,3.0")), {}},
      {"every value times 1e-25 (no unit)", write(Scaled(good, "e-25")), {}},
      {"most samples (0, 0, 0)", write(GoodLog(200) + Lines(300, "0,0,0\n")), {}},
      {"coplanar samples (z constant)",
       write(good.substr(0, 15) +
             [] {
               std::string t;
               for (int i = 0; i < 100; ++i) {
                 t += std::to_string(50 * std::cos(0.1 * i)) + "," +
                      std::to_string(50 * std::sin(0.1 * i)) + ",7\n";
               }
               return t;
             }()),
       {}},
      {"output file exists", write(good), {"-o", "EXISTING"}},
      {"-o is the input, --force", write(good), {"-o", "INPUT", "--force"}},
      {"-o and --plot the same file, --force",
       write(good),
       {"-o", "EXISTING", "--plot", "EXISTING", "--force"}},
      {"--format c-header, W beyond float",
       // 1e-20-sized readings calibrated to 1e20: W is about 2e39, above FLT_MAX.
       write(Scaled(good, "e-21")),
       {"--field", "1e20", "--format", "c-header"}},
      {"--apply, asymmetric soft_iron", write(good), {"--apply", "ASYMMETRIC"}},
      {"--apply, newer format version", write(good), {"--apply", "NEWER"}},
      {"--apply, not JSON", write(good), {"--apply", "NOTJSON"}},
      {"--apply, uT calibration on gauss input",
       write("mag_x_gauss,mag_y_gauss,mag_z_gauss\n0.1,0.2,0.3\n"),
       {"--apply", "MICROTESLA"}},
  };
  return cases;
}

std::string TableRow(const std::string& a, const std::string& b, const std::string& c) {
  auto escape = [](std::string s) {
    std::string out;
    for (char ch : s) out += ch == '|' ? std::string("\\|") : std::string(1, ch);
    return out;
  };
  return "| " + escape(a) + " | " + b + " | " + escape(c) + " |";
}

TEST_F(MagcalFitTest, ReadmeBadInputsTableIsTrue) {
  std::vector<std::string> generated = {
      TableRow(
          "input", "exit",
          "message on stderr (FILE: the input, OUT: the -o file, CAL: the --apply file)"),
      "|---|---|---|"};
  for (const BadInput& c : BadInputs()) {
    const fs::path input = Path("input.csv");
    fs::remove_all(input);
    c.make(input);
    const fs::path existing = Path("existing.json");
    Spit(existing, "{}");
    // Calibration files for --apply, each wrong in one way.
    const std::string good_cal =
        R"({"format": "magcal-calibration/1", "offset": [1, 2, 3],
      "soft_iron": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "field_strength": 50})";
    const std::map<std::string, std::string> calibrations = {
        {"ASYMMETRIC",
         std::regex_replace(good_cal, std::regex(R"(\[\[1, 0, 0\])"), "[[1, 0.5, 0]")},
        {"NEWER",
         std::regex_replace(good_cal, std::regex("calibration/1"), "calibration/3")},
        {"NOTJSON", "offset = 1, 2, 3\n"},
        {"MICROTESLA",
         std::regex_replace(good_cal, std::regex("\"field_strength\": 50"),
                            "\"field_strength\": 50, \"raw_units\": \"uT\"")}};
    std::vector<std::string> args = {input.string()};
    for (std::string a : c.extra_args) {
      if (a == "EXISTING") {
        a = existing.string();
      } else if (a == "INPUT") {
        a = input.string();
      } else if (calibrations.count(a) != 0) {
        Spit(Path("cal.json"), calibrations.at(a));
        a = Path("cal.json").string();
      }
      args.push_back(a);
    }
    const RunResult r = Run(args);
    std::string first = r.err.substr(0, r.err.find('\n'));
    for (const auto& [from, to] :
         {std::pair{input.string(), std::string("FILE")},
          std::pair{existing.string(), std::string("OUT")},
          std::pair{Path("cal.json").string(), std::string("CAL")}}) {
      for (std::size_t at; (at = first.find(from)) != std::string::npos;) {
        first.replace(at, from.size(), to);
      }
    }
    generated.push_back(TableRow(c.name, std::to_string(r.exit_code), "`" + first + "`"));
  }
  std::string expected;
  for (const auto& row : generated) expected += row + "\n";

  // The table in docs/magcal_fit.md: the lines starting with '|' in the "## Bad inputs"
  // section.
  const std::string manual =
      Slurp(fs::path(MAGCAL_SOURCE_DIR) / "docs" / "magcal_fit.md");
  const std::size_t section = manual.find("\n## Bad inputs\n");
  ASSERT_NE(section, std::string::npos)
      << "docs/magcal_fit.md has no '## Bad inputs' section";
  const std::size_t next = manual.find("\n## ", section + 1);
  std::istringstream body(manual.substr(section, next - section));
  std::string line, table;
  while (std::getline(body, line)) {
    if (!line.empty() && line[0] == '|') table += line + "\n";
  }
  EXPECT_EQ(table, expected)
      << "docs/magcal_fit.md's Bad inputs table is out of date; magcal_fit gives now:\n"
      << expected;
}

}  // namespace
}  // namespace magcal
