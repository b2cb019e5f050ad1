#include "magcal/export.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

namespace magcal {
namespace {

// Values chosen to break a naive printer: integers (need a '.' before 'f'), thirds (need
// 9 digits to round-trip a float), a tiny and a huge magnitude (exponent form),
// negatives.
Calibration TrickyCalibration() {
  Calibration calibration;
  calibration.offset = Eigen::Vector3d(-14.2737, 1.0 / 3.0, 1.0e20);
  calibration.soft_iron << 1.0, 1.0 / 3.0, -2.5e-7, 1.0 / 3.0, 0.987654321, 0.0, -2.5e-7,
      0.0, 2.0;
  calibration.field_strength = 48.5;
  calibration.raw_units = "uT";
  calibration.field_units = "uT";
  return calibration;
}

ExportInfo SomeInfo() {
  ExportInfo info;
  info.date_utc = "2026-12-13T01:02:03Z";
  info.samples = 14326;
  info.model = "symmetric";
  info.predicted_heading_error_deg = 0.123;
  return info;
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

void WriteFile(const std::string& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
}

// Compiles `c_program` (which includes "calibration_data.h" = `header`) with the
// project's C compiler in strict C99, runs it, and returns what it printed. Fails the
// test on any compiler diagnostic or non-zero exit.
std::string CompileAndRun(const std::string& header, const std::string& c_program,
                          const std::string& name) {
  const std::string dir = ::testing::TempDir() + "magcal_c_header_" + name;
  std::system(("rm -rf '" + dir + "' && mkdir -p '" + dir + "'").c_str());
  WriteFile(dir + "/calibration_data.h", header);
  WriteFile(dir + "/main.c", c_program);
  const std::string compile = std::string("'") + MAGCAL_C_COMPILER +
                              "' -std=c99 -Wall -Wextra -pedantic -Werror -o '" + dir +
                              "/main' '" + dir + "/main.c' > '" + dir + "/cc.log' 2>&1";
  EXPECT_EQ(std::system(compile.c_str()), 0) << compile << "\n"
                                             << ReadFile(dir + "/cc.log");
  const std::string run = "'" + dir + "/main' > '" + dir + "/out.txt'";
  EXPECT_EQ(std::system(run.c_str()), 0) << run;
  return ReadFile(dir + "/out.txt");
}

// Prints every value with %a: hexadecimal, so exact.
const char kPrintValues[] = R"(#include <stdio.h>
#include "calibration_data.h"
#include "calibration_data.h" /* twice: the guard must hold */
static const float kOffset[3] = MAGCAL_CAL_OFFSET;
static const float kSoftIron[3][3] = MAGCAL_CAL_SOFT_IRON;
static const float kAlignment[3][3] = MAGCAL_CAL_ALIGNMENT;
static const float kField = MAGCAL_CAL_FIELD_STRENGTH;
int main(void) {
  int i, j;
  for (i = 0; i < 3; ++i) printf("%a\n", (double)kOffset[i]);
  for (i = 0; i < 3; ++i)
    for (j = 0; j < 3; ++j) printf("%a\n", (double)kSoftIron[i][j]);
  for (i = 0; i < 3; ++i)
    for (j = 0; j < 3; ++j) printf("%a\n", (double)kAlignment[i][j]);
  printf("%a\n", (double)kField);
  return 0;
}
)";

// A rotation of the joint fit: not round, every entry non-zero.
Eigen::Matrix3d SomeRotation() {
  return (Eigen::AngleAxisd(0.05, Eigen::Vector3d(1, -2, 0.5).normalized()) *
          Eigen::AngleAxisd(1.0, Eigen::Vector3d::UnitZ()))
      .toRotationMatrix();
}

TEST(CHeader, CompilesAsC99AndEveryFloatRoundTrips) {
  for (const bool aligned : {false, true}) {
    Calibration calibration = TrickyCalibration();
    if (aligned) calibration.alignment = SomeRotation();
    std::string header, error;
    ASSERT_TRUE(to_c_header(calibration, SomeInfo(), &header, &error)) << error;
    std::istringstream printed(CompileAndRun(header, kPrintValues, "roundtrip"));
    std::vector<double> expected(calibration.offset.data(),
                                 calibration.offset.data() + 3);
    for (const Eigen::Matrix3d& m : {calibration.soft_iron, calibration.rotation()}) {
      for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) expected.push_back(m(i, j));  // row-major
      }
    }
    expected.push_back(calibration.field_strength);
    for (double value : expected) {
      std::string line;
      ASSERT_TRUE(std::getline(printed, line)) << "the C program printed too few values";
      // Exact: the header holds the float nearest to each double, and %.9g round-trips
      // any float, so the C compiler must read back that very float.
      EXPECT_EQ(std::strtof(line.c_str(), nullptr), static_cast<float>(value))
          << "value " << value << " came back as " << line;
    }
  }
}

// The header's numbers applied in C, in float, as firmware applies them
// (firmware/app/calibration.c): R (W (raw - b)) agrees with Calibration::apply() in
// double to float precision, with and without an alignment, and with the alignment it
// is R times the result without.
TEST(CHeader, AppliedInCTheHeaderAgreesWithTheLibrary) {
  Calibration calibration;
  calibration.offset = Eigen::Vector3d(-14.2737, 0.3695, -74.5737);
  calibration.soft_iron << 1.01, 0.02, -0.03, 0.02, 0.99, 0.01, -0.03, 0.01, 1.1;
  calibration.field_strength = 48.5;
  Eigen::Matrix3Xd raw(3, 5);
  raw << 30, -60, 0.5, -14.3, 12, -20, 45, 0.1, 0.37, -33, 10, -110, -74, -30, 5;
  std::string program = "#include <stdio.h>\n#include \"calibration_data.h\"\n";
  program += "static const float kRaw[5][3] = {";
  for (int i = 0; i < raw.cols(); ++i) {
    char text[96];
    std::snprintf(text, sizeof(text), "%s{%#.9gf, %#.9gf, %#.9gf}", i == 0 ? "" : ", ",
                  raw(0, i), raw(1, i), raw(2, i));
    program += text;
  }
  program += R"(};
static const float kOffset[3] = MAGCAL_CAL_OFFSET;
static const float kSoftIron[3][3] = MAGCAL_CAL_SOFT_IRON;
static const float kAlignment[3][3] = MAGCAL_CAL_ALIGNMENT;
int main(void) {
  int n, i, j;
  for (n = 0; n < 5; ++n) {
    float centred[3], scaled[3], h[3];
    for (i = 0; i < 3; ++i) centred[i] = kRaw[n][i] - kOffset[i];
    for (i = 0; i < 3; ++i) {
      scaled[i] = 0.0f;
      for (j = 0; j < 3; ++j) scaled[i] += kSoftIron[i][j] * centred[j];
    }
    for (i = 0; i < 3; ++i) {
      h[i] = 0.0f;
      for (j = 0; j < 3; ++j) h[i] += kAlignment[i][j] * scaled[j];
    }
    printf("%a %a %a\n", (double)h[0], (double)h[1], (double)h[2]);
  }
  return 0;
}
)";
  Calibration aligned = calibration;
  aligned.alignment = SomeRotation();
  for (const Calibration* c : {&calibration, &aligned}) {
    std::string header, error;
    ASSERT_TRUE(to_c_header(*c, SomeInfo(), &header, &error)) << error;
    std::istringstream printed(
        CompileAndRun(header, program, c->alignment ? "apply_aligned" : "apply"));
    for (int n = 0; n < raw.cols(); ++n) {
      std::string x, y, z;
      ASSERT_TRUE(printed >> x >> y >> z) << "the C program printed too few samples";
      const Eigen::Vector3d in_c(std::strtod(x.c_str(), nullptr),
                                 std::strtod(y.c_str(), nullptr),
                                 std::strtod(z.c_str(), nullptr));
      const Eigen::Vector3d expected = c->apply(raw.col(n));
      EXPECT_EQ(expected, c->rotation() * calibration.apply(raw.col(n)));
      // float: about 6e-8 relative per rounding, a few dozen roundings; 1e-6 of the
      // field's scale (the centred sample reaches 100 uT) leaves room and would catch a
      // missing R (a 0.05 rad rotation moves h by 5 %).
      EXPECT_LT((in_c - expected).norm(), 1e-6 * 100.0)
          << "sample " << n << (c->alignment ? " (aligned)" : "") << ": C "
          << in_c.transpose() << ", library " << expected.transpose();
    }
  }
}

TEST(CHeader, AlignmentIsNamedInTheComment) {
  Calibration calibration = TrickyCalibration();
  std::string header, error;
  ASSERT_TRUE(to_c_header(calibration, SomeInfo(), &header, &error)) << error;
  EXPECT_NE(header.find("calibrated = R * (W * (raw - offset))"), std::string::npos)
      << header;
  EXPECT_NE(header.find("R = I: no alignment was estimated"), std::string::npos)
      << header;
  EXPECT_NE(header.find("#define MAGCAL_CAL_ALIGNMENT {{1.0f, 0.0f, 0.0f}, {0.0f, 1.0f, "
                        "0.0f}, {0.0f, 0.0f, 1.0f}}"),
            std::string::npos)
      << header;
  calibration.alignment = SomeRotation();
  ASSERT_TRUE(to_c_header(calibration, SomeInfo(), &header, &error)) << error;
  EXPECT_NE(header.find("MAGCAL_CAL_ALIGNMENT is R, row-major"), std::string::npos)
      << header;
}

TEST(CHeader, DefinesExactlyTheAgreedMacros) {
  std::string header, error;
  ASSERT_TRUE(to_c_header(TrickyCalibration(), SomeInfo(), &header, &error)) << error;
  const std::regex define(R"(#define\s+(\w+))");
  std::vector<std::string> names;
  for (std::sregex_iterator it(header.begin(), header.end(), define), end; it != end;
       ++it) {
    names.push_back((*it)[1]);
  }
  EXPECT_EQ(names,
            (std::vector<std::string>{"MAGCAL_CALIBRATION_DATA_H_", "MAGCAL_CAL_OFFSET",
                                      "MAGCAL_CAL_SOFT_IRON", "MAGCAL_CAL_ALIGNMENT",
                                      "MAGCAL_CAL_FIELD_STRENGTH"}));
  EXPECT_NE(header.find("#ifndef MAGCAL_CALIBRATION_DATA_H_"), std::string::npos);
  EXPECT_NE(header.find("#define MAGCAL_CAL_FIELD_STRENGTH 48.5f"), std::string::npos);
  // Integers get a decimal point: "1f" is not a C float literal.
  EXPECT_NE(header.find("{{1.0f, 0.333333343f, -2.49999999e-07f}"), std::string::npos)
      << header;
}

TEST(CHeader, CommentCarriesDateSamplesModelHeadingErrorAndUnits) {
  std::string header, error;
  ASSERT_TRUE(to_c_header(TrickyCalibration(), SomeInfo(), &header, &error)) << error;
  for (const char* expected : {"2026-12-13T01:02:03Z", "14326", "symmetric",
                               "0.123 deg RMS", "raw units:               uT"}) {
    EXPECT_NE(header.find(expected), std::string::npos)
        << "missing '" << expected << "'\n"
        << header;
  }
}

TEST(CHeader, UnknownInfoAndHostileUnitsStayInsideTheComment) {
  Calibration calibration = TrickyCalibration();
  calibration.raw_units = "*/ #error broken";
  calibration.field_units.clear();
  std::string header, error;
  ASSERT_TRUE(to_c_header(calibration, ExportInfo(), &header, &error)) << error;
  EXPECT_NE(header.find("samples:                 unknown"), std::string::npos) << header;
  // Would fail to compile if "*/" closed the comment early.
  CompileAndRun(header, kPrintValues, "hostile");
}

TEST(CHeader, RefusesInvalidCalibrations) {
  struct Case {
    const char* name;
    Calibration calibration;
    const char* reason;
  };
  std::vector<Case> cases;
  Calibration nan_offset = TrickyCalibration();
  nan_offset.offset.y() = std::numeric_limits<double>::quiet_NaN();
  cases.push_back({"nan offset", nan_offset, "non-finite"});
  Calibration asymmetric = TrickyCalibration();
  asymmetric.soft_iron(0, 1) = 0.5;
  cases.push_back({"asymmetric", asymmetric, "symmetric"});
  Calibration zero_field = TrickyCalibration();
  zero_field.field_strength = 0.0;
  cases.push_back({"zero field", zero_field, "field_strength"});
  Calibration too_big = TrickyCalibration();
  too_big.soft_iron *= 1e39;  // valid as a double (Calibration::Validate), not a float
  cases.push_back({"beyond float", too_big, "float range"});
  cases.push_back({"beyond float, named", too_big, "MAGCAL_CAL_SOFT_IRON[0][0] = "});
  Calibration huge_offset = TrickyCalibration();
  huge_offset.offset.x() = 1e39;  // beyond any reading: refused by Validate
  cases.push_back({"huge offset", huge_offset, "offset has a value beyond"});

  for (const Case& c : cases) {
    std::string header = "untouched", error;
    EXPECT_FALSE(to_c_header(c.calibration, SomeInfo(), &header, &error)) << c.name;
    EXPECT_EQ(header, "untouched") << c.name;
    EXPECT_NE(error.find(c.reason), std::string::npos) << c.name << ": " << error;
  }
}

TEST(CHeader, ExportInfoComesFromTheFitSummary) {
  FitSummary summary;
  summary.samples_used = 777;
  summary.model = Model::kDiagonal;
  summary.predicted_heading_error_deg = 0.42;
  const ExportInfo info = export_info(summary, "2026-01-02T03:04:05Z");
  EXPECT_EQ(info.samples, 777);
  EXPECT_EQ(info.model, "diagonal");
  EXPECT_EQ(info.predicted_heading_error_deg, 0.42);
  EXPECT_EQ(info.date_utc, "2026-01-02T03:04:05Z");
  // Not computed (the default 0) reads "unknown", never "0 deg".
  summary.predicted_heading_error_deg = 0.0;
  std::string header, error;
  ASSERT_TRUE(
      to_c_header(TrickyCalibration(), export_info(summary, "now"), &header, &error));
  EXPECT_NE(header.find("predicted heading error: unknown"), std::string::npos) << header;
}

TEST(CHeader, UtcTimestampHasTheIsoShape) {
  EXPECT_TRUE(std::regex_match(utc_now_iso8601(),
                               std::regex(R"(\d{4}-\d{2}-\d{2}T\d{2}:\d{2}:\d{2}Z)")));
}

}  // namespace
}  // namespace magcal
