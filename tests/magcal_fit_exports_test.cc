// magcal_fit's outputs for other programs, run as a user would: --format c-header (the
// header compiles as C and holds the fitted floats), --apply (streams calibrated CSV) and
// --plot (a well-formed SVG, never over an existing file without --force).
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "magcal/calibration.h"
#include "magcal/json.h"
#include "magcal/read.h"
#include "support/files.h"
#include "svg_check.h"

namespace magcal {
namespace {

namespace fs = std::filesystem;

const std::string kSample =
    std::string(MAGCAL_SOURCE_DIR) + "/examples/data/mpu9250_sample.csv";

using testing::Slurp;

struct RunResult {
  int exit_code = -1;
  std::string out, err;
};

class MagcalFitExports : public testing::ScratchFolderTest {
 protected:
  MagcalFitExports() : ScratchFolderTest("magcal_fit_exports") {}

  // Runs `program` with `args`; none of them may contain a single quote.
  RunResult Run(const std::string& program, const std::vector<std::string>& args) {
    std::string command = "'" + program + "'";
    for (const std::string& a : args) command += " '" + a + "'";
    command += " >'" + Path("stdout").string() + "' 2>'" + Path("stderr").string() + "'";
    const int status = std::system(command.c_str());
    return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, Slurp(Path("stdout")),
            Slurp(Path("stderr"))};
  }
  RunResult Fit(const std::vector<std::string>& args) {
    return Run(MAGCAL_FIT_PATH, args);
  }
};

TEST_F(MagcalFitExports, CHeaderCompilesAndHoldsTheFittedFloats) {
  const RunResult json = Fit({kSample, "-o", Path("cal.json").string()});
  ASSERT_EQ(json.exit_code, 0) << json.err;
  Calibration fitted;
  std::string error;
  ASSERT_TRUE(load_calibration(Path("cal.json").string(), &fitted, &error)) << error;

  const RunResult header = Fit({kSample, "--format", "c-header"});
  ASSERT_EQ(header.exit_code, 0) << header.err;
  std::ofstream(Path("calibration_data.h")) << header.out;
  std::ofstream(Path("main.c")) << R"(#include <stdio.h>
#include "calibration_data.h"
static const float kOffset[3] = MAGCAL_CAL_OFFSET;
static const float kSoftIron[3][3] = MAGCAL_CAL_SOFT_IRON;
static const float kField = MAGCAL_CAL_FIELD_STRENGTH;
int main(void) {
  int i, j;
  for (i = 0; i < 3; ++i) printf("%a\n", (double)kOffset[i]);
  for (i = 0; i < 3; ++i) for (j = 0; j < 3; ++j) printf("%a\n", (double)kSoftIron[i][j]);
  printf("%a\n", (double)kField);
  return 0;
}
)";
  const std::string compile = std::string("'") + MAGCAL_C_COMPILER +
                              "' -std=c99 -Wall -Wextra -pedantic -Werror -o '" +
                              Path("main").string() + "' '" + Path("main.c").string() +
                              "' 2>'" + Path("cc.log").string() + "'";
  ASSERT_EQ(std::system(compile.c_str()), 0) << Slurp(Path("cc.log")) << header.out;
  const RunResult values = Run(Path("main").string(), {});
  ASSERT_EQ(values.exit_code, 0);
  std::istringstream lines(values.out);
  std::vector<double> expected(fitted.offset.data(), fitted.offset.data() + 3);
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) expected.push_back(fitted.soft_iron(i, j));
  }
  expected.push_back(fitted.field_strength);
  for (double value : expected) {
    std::string line;
    ASSERT_TRUE(std::getline(lines, line));
    // The JSON's doubles and the header's floats come from the same fit: the header holds
    // the nearest float, exactly (the JSON prints 17 digits, so it round-trips too).
    EXPECT_EQ(std::strtof(line.c_str(), nullptr), static_cast<float>(value)) << line;
  }
  EXPECT_NE(header.out.find("samples:                 14326"), std::string::npos)
      << header.out;
}

// A calibration that does not fit in floats: the reason on stderr, nothing on stdout
// (an "#error" line there would only fail at the firmware build, after `> cal.h`
// succeeded), exit 5: the output cannot be made (docs/exit_codes.md).
TEST_F(MagcalFitExports, CHeaderBeyondFloatFailsOnStderr) {
  // The sample's readings times 1e-21, calibrated to a field of 1e20: W is about 2e39,
  // above FLT_MAX (3.4e38); the doubles are valid (Calibration::Validate).
  std::ifstream in(kSample);
  std::ofstream out(Path("tiny.csv"));
  std::string line;
  std::getline(in, line);
  out << line << "\n";
  while (std::getline(in, line)) {
    std::string scaled;
    for (char c : line) scaled += c == ',' ? std::string("e-21,") : std::string(1, c);
    out << scaled << "e-21\n";
  }
  out.close();
  const RunResult r =
      Fit({Path("tiny.csv").string(), "--field", "1e20", "--format", "c-header"});
  EXPECT_EQ(r.exit_code, 5) << r.err;
  EXPECT_EQ(r.out, "");
  EXPECT_EQ(r.err.rfind("magcal_fit: ", 0), 0u) << r.err;
  EXPECT_NE(r.err.find("float"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("MAGCAL_CAL_SOFT_IRON"), std::string::npos) << r.err;
}

// --apply compares the calibration's raw units with the input's: both known and
// different is refused, naming both, before any output.
TEST_F(MagcalFitExports, ApplyRefusesOtherUnits) {
  std::ifstream in(kSample);
  std::ofstream ut(Path("ut.csv")), gauss(Path("gauss.csv"));
  std::string line;
  std::getline(in, line);
  ut << "mag_x_uT,mag_y_uT,mag_z_uT\n";
  gauss << "mag_x_gauss,mag_y_gauss,mag_z_gauss\n";
  while (std::getline(in, line)) {
    ut << line << "\n";
    gauss << line << "\n";
  }
  ut.close();
  gauss.close();
  ASSERT_EQ(Fit({Path("ut.csv").string(), "-o", Path("cal.json").string()}).exit_code, 0);
  const RunResult r =
      Fit({"--apply", Path("cal.json").string(), Path("gauss.csv").string()});
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(r.err.find("'uT'"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("'gauss'"), std::string::npos) << r.err;
  EXPECT_EQ(r.out, "");
  EXPECT_EQ(
      Fit({"--apply", Path("cal.json").string(), Path("ut.csv").string()}).exit_code, 0);
}

TEST_F(MagcalFitExports, ApplyStreamsTheCalibratedSamples) {
  ASSERT_EQ(Fit({kSample, "-o", Path("cal.json").string()}).exit_code, 0);
  const RunResult applied = Fit({"--apply", Path("cal.json").string(), kSample});
  ASSERT_EQ(applied.exit_code, 0) << applied.err;

  Calibration calibration;
  std::string error;
  ASSERT_TRUE(load_calibration(Path("cal.json").string(), &calibration, &error)) << error;
  Samples raw, calibrated;
  ASSERT_TRUE(read_samples(kSample, ReadOptions(), &raw).ok());
  std::istringstream csv(applied.out);
  const ReadReport report = read_samples(csv, ReadOptions(), &calibrated);
  ASSERT_TRUE(report.ok()) << report.message;
  ASSERT_EQ(calibrated.size(), raw.size());
  EXPECT_EQ(calibrated.line_numbers, raw.line_numbers);
  const Eigen::Matrix3Xd expected = calibration.apply_batch(raw.raw);
  // 9 significant digits of values below 100: 1e-6 absolute, with margin.
  EXPECT_LT((calibrated.raw - expected).cwiseAbs().maxCoeff(), 1e-5);
}

// A version 2 calibration with an alignment R: --apply writes R times what the same
// calibration without it writes (h = R W (m - b)); one whose alignment is not a
// rotation is refused naming the field, before any output.
TEST_F(MagcalFitExports, ApplyRotatesByTheAlignment) {
  ASSERT_EQ(Fit({kSample, "-o", Path("cal.json").string()}).exit_code, 0);
  Calibration calibration;
  std::string error;
  ASSERT_TRUE(load_calibration(Path("cal.json").string(), &calibration, &error)) << error;
  Calibration aligned = calibration;
  Eigen::Matrix3d r;  // the AK8963 -> MPU-9250 accelerometer axes, a rotation
  r << 0, 1, 0, 1, 0, 0, 0, 0, -1;
  aligned.alignment = r;
  aligned.dip = Dip{64.0, DipSource::kGiven};
  std::ofstream(Path("aligned.json")) << to_json(aligned);
  const RunResult plain = Fit({"--apply", Path("cal.json").string(), kSample});
  const RunResult rotated = Fit({"--apply", Path("aligned.json").string(), kSample});
  ASSERT_EQ(plain.exit_code, 0) << plain.err;
  ASSERT_EQ(rotated.exit_code, 0) << rotated.err;
  Samples without, with;
  std::istringstream plain_csv(plain.out), rotated_csv(rotated.out);
  ASSERT_TRUE(read_samples(plain_csv, ReadOptions(), &without).ok());
  ASSERT_TRUE(read_samples(rotated_csv, ReadOptions(), &with).ok());
  ASSERT_EQ(with.size(), without.size());
  // R permutes and negates: the 9 printed digits are the same digits.
  EXPECT_EQ(with.raw, r * without.raw);

  std::string text = to_json(aligned);
  text.replace(text.find("[0.0, 0.0, -1.0]"), 16, "[0.0, 0.0, 1.0]");  // a reflection
  std::ofstream(Path("reflection.json")) << text;
  const RunResult refused = Fit({"--apply", Path("reflection.json").string(), kSample});
  EXPECT_EQ(refused.exit_code, 1);
  EXPECT_NE(refused.err.find("alignment is not a rotation"), std::string::npos)
      << refused.err;
  EXPECT_EQ(refused.out, "");
}

TEST_F(MagcalFitExports, ApplyReportsBadCalibrationInputAndUsage) {
  std::ofstream(Path("bad.json"))
      << R"({"format": "magcal-calibration/1", "offset": [0, 0],
    "soft_iron": [[1,0,0],[0,1,0],[0,0,1]], "field_strength": 1})";
  const RunResult bad = Fit({"--apply", Path("bad.json").string(), kSample});
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_NE(bad.err.find("offset"), std::string::npos) << bad.err;
  EXPECT_TRUE(bad.out.empty());

  ASSERT_EQ(Fit({kSample, "-o", Path("cal.json").string()}).exit_code, 0);
  const RunResult missing =
      Fit({"--apply", Path("cal.json").string(), Path("none.csv").string()});
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_NE(missing.err.find("none.csv"), std::string::npos) << missing.err;

  const RunResult usage =
      Fit({"--apply", Path("cal.json").string(), kSample, "-o", Path("x.json").string()});
  EXPECT_EQ(usage.exit_code, 3) << usage.err;
}

TEST_F(MagcalFitExports, PlotWritesWellFormedSvgAndNeverOverwritesWithoutForce) {
  const std::string svg_path = Path("fit.svg").string();
  const RunResult first = Fit({kSample, "--plot", svg_path});
  ASSERT_EQ(first.exit_code, 0) << first.err;
  const std::string svg = Slurp(svg_path);
  std::string error;
  EXPECT_TRUE(test::IsWellFormedXml(svg, &error)) << error;
  EXPECT_NE(svg.find("14326 samples, 2000 drawn per panel"), std::string::npos);
  for (const char* panel : {"raw", "calibrated", "coverage", "residuals"}) {
    EXPECT_NE(svg.find(std::string("<g id=\"") + panel + "\">"), std::string::npos)
        << panel;
  }

  std::ofstream(svg_path) << "keep me";
  const RunResult refused = Fit({kSample, "--plot", svg_path});
  EXPECT_EQ(refused.exit_code, 5);  // an output exists
  EXPECT_NE(refused.err.find("--force"), std::string::npos) << refused.err;
  EXPECT_EQ(Slurp(svg_path), "keep me");
  const RunResult forced = Fit({kSample, "--plot", svg_path, "--force"});
  ASSERT_EQ(forced.exit_code, 0) << forced.err;
  EXPECT_TRUE(test::IsWellFormedXml(Slurp(svg_path), &error)) << error;
}

// --apply fits nothing: a flag that only a fit uses is refused, not silently ignored.
TEST_F(MagcalFitExports, ApplyRefusesTheFlagsOnlyAFitUses) {
  ASSERT_EQ(Fit({kSample, "-o", Path("cal.json").string()}).exit_code, 0);
  const std::string svg = Path("fit.svg").string();
  for (const std::vector<std::string>& flag :
       std::vector<std::vector<std::string>>{{"--plot", svg},
                                             {"--model", "sphere"},
                                             {"--format", "json"},
                                             {"--loss", "none"},
                                             {"--field", "48uT"},
                                             {"--max-heading-error", "2"},
                                             {"--force"}}) {
    std::vector<std::string> args = {"--apply", Path("cal.json").string(), kSample};
    args.insert(args.end(), flag.begin(), flag.end());
    const RunResult r = Fit(args);
    EXPECT_EQ(r.exit_code, 3) << flag[0] << ": " << r.err;  // bad usage
    EXPECT_NE(r.err.find("drop " + flag[0]), std::string::npos) << r.err;
    EXPECT_EQ(r.out, "") << flag[0];
    EXPECT_FALSE(fs::exists(svg)) << flag[0];
  }
}

// Samples of a field of 50 about (20, -10, 5) whose directions stay within
// `cap_degrees` of +Z (180: the whole sphere), on a Fibonacci lattice, noise-free, as
// "x,y,z" lines under a header.
std::string CapLog(double cap_degrees, int samples = 800) {
  std::string text = "mx,my,mz\n";
  const double golden = M_PI * (3.0 - std::sqrt(5.0));
  const double z_min = std::cos(cap_degrees * M_PI / 180.0);
  for (int i = 0; i < samples; ++i) {
    const double z = 1.0 - (1.0 - z_min) * (i + 0.5) / samples;
    const double r = std::sqrt(1.0 - z * z);
    char line[96];
    std::snprintf(line, sizeof line, "%.4f,%.4f,%.4f\n",
                  20 + 50 * r * std::cos(golden * i), -10 + 50 * r * std::sin(golden * i),
                  5 + 50 * z);
    text += line;
  }
  return text;
}

// --plot on a refusal: the figure is written then too (it shows which directions are
// missing), titled with the refusal; the exit code stays the refusal's and stderr's first
// line the one sentence to act on.
TEST_F(MagcalFitExports, PlotOnARefusalIsTitledWithIt) {
  struct Case {
    const char* name;
    std::string log;
    const char* status;   // in the title
    const char* outline;  // what the raw panels draw
  };
  std::string flat = "mx,my,mz\n";  // coplanar: degenerate, no fit at all
  for (int i = 0; i < 100; ++i) {
    flat += std::to_string(50 * std::cos(0.1 * i)) + "," +
            std::to_string(50 * std::sin(0.1 * i)) + ",7\n";
  }
  for (const Case& c :
       {Case{"cap", CapLog(60.0), "refused (ill-conditioned)", "and refused fit"},
        Case{"flat", flat, "refused (degenerate data)", "and sphere about the centre"}}) {
    const std::string input = Path(std::string(c.name) + ".csv").string();
    std::ofstream(input) << c.log;
    const std::string svg_path = Path(std::string(c.name) + ".svg").string();
    // The noise-free cap pins the calibration down, so the predicted heading error
    // accepts it; a coverage rule (--min-coverage) refuses it after the fit.
    const RunResult r = Fit({input, "--plot", svg_path, "--min-coverage", "50"});
    EXPECT_EQ(r.exit_code, 2) << c.name << ": " << r.err;
    EXPECT_EQ(r.err.find("magcal_fit: " + input + ": cannot calibrate"), 0u) << r.err;
    EXPECT_NE(r.err.find("wrote the refusal's figure to " + svg_path), std::string::npos)
        << r.err;
    ASSERT_TRUE(fs::exists(svg_path)) << c.name;
    const std::string svg = Slurp(svg_path);
    std::string error;
    EXPECT_TRUE(test::IsWellFormedXml(svg, &error)) << c.name << ": " << error;
    EXPECT_NE(svg.find("<title>" + std::string(c.status)), std::string::npos) << c.name;
    EXPECT_NE(svg.find(c.outline), std::string::npos) << c.name;
    EXPECT_NE(svg.find("no calibration written"), std::string::npos) << c.name;
  }
}

}  // namespace
}  // namespace magcal
