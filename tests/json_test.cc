#include "magcal/json.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <vector>

namespace magcal {
namespace {

using ::testing::HasSubstr;

Calibration Example() {
  Calibration c;
  c.offset = Eigen::Vector3d(-14.2737, 0.3695, -74.5737);
  c.soft_iron << 1.01, 0.02, -0.03, 0.02, 0.99, 0.01, -0.03, 0.01, 1.1;
  c.field_strength = 48.5;
  c.raw_units = "uT";
  c.field_units = "uT";
  return c;
}

void ExpectSame(const Calibration& a, const Calibration& b) {
  // The writer prints 17 significant digits, so the round trip is exact.
  EXPECT_EQ(a.offset, b.offset);
  EXPECT_EQ(a.soft_iron, b.soft_iron);
  EXPECT_EQ(a.field_strength, b.field_strength);
  EXPECT_EQ(a.raw_units, b.raw_units);
  EXPECT_EQ(a.field_units, b.field_units);
  ASSERT_EQ(a.alignment.has_value(), b.alignment.has_value());
  if (a.alignment) EXPECT_EQ(*a.alignment, *b.alignment);
  ASSERT_EQ(a.dip.has_value(), b.dip.has_value());
  if (a.dip) {
    EXPECT_EQ(a.dip->degrees, b.dip->degrees);
    EXPECT_EQ(a.dip->source, b.dip->source);
  }
}

// A calibration of the joint fit: a rotation (not a round one) and an estimated dip.
Calibration AlignedExample() {
  Calibration c = Example();
  c.alignment = (Eigen::AngleAxisd(0.031, Eigen::Vector3d(1, -2, 0.5).normalized()) *
                 Eigen::AngleAxisd(1.0 / 3.0, Eigen::Vector3d::UnitZ()))
                    .toRotationMatrix();
  c.dip = Dip{64.123456789012345, DipSource::kEstimated};
  return c;
}

TEST(JsonTest, RoundTripIsExact) {
  const Calibration c = Example();
  Calibration back;
  std::string error;
  ASSERT_TRUE(calibration_from_json(to_json(c), &back, &error)) << error;
  ExpectSame(c, back);
}

TEST(JsonTest, RoundTripOverRandomCalibrations) {
  // 200 random SPD matrices W = R diag(e) R^T, eigenvalues 0.6-1.4, random offsets.
  constexpr int kTrials = 200;
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> eig(0.6, 1.4), off(-500, 500);
  for (int t = 0; t < kTrials; ++t) {
    Calibration c;
    const Eigen::Quaterniond q = Eigen::Quaterniond::UnitRandom();
    const Eigen::Matrix3d r = q.toRotationMatrix();
    const Eigen::Matrix3d w =
        r * Eigen::Vector3d(eig(rng), eig(rng), eig(rng)).asDiagonal() * r.transpose();
    c.soft_iron = 0.5 * (w + w.transpose());
    c.offset = Eigen::Vector3d(off(rng), off(rng), off(rng));
    c.field_strength = eig(rng) * 50;
    Calibration back;
    std::string error;
    ASSERT_TRUE(calibration_from_json(to_json(c), &back, &error)) << error;
    ExpectSame(c, back);
  }
}

TEST(JsonTest, SummaryAndReportFieldsAreWritten) {
  FitSummary summary;
  summary.status = FitStatus::kOk;
  summary.model = Model::kSymmetric;
  summary.rms_before = 3.5;
  summary.rms_after = std::nan("");  // written as null, never as NaN
  summary.coverage.fraction = 0.8;
  ReadReport report;
  report.samples_kept = 10;
  report.errors.push_back({5, "non-finite value in field 1 ('nan')"});
  const std::string text = to_json(Example(), &summary, &report);
  EXPECT_THAT(text, HasSubstr("\"format\": \"magcal-calibration/1\""));
  EXPECT_THAT(text, HasSubstr("\"model\": \"symmetric\""));
  EXPECT_THAT(text, HasSubstr("\"rms_after\": null"));
  EXPECT_THAT(text, HasSubstr("\"fraction\": 0.8"));
  EXPECT_THAT(text, HasSubstr("\"line\": 5"));
  EXPECT_THAT(text, ::testing::Not(HasSubstr("NaN")));
  // The extra sections do not stop it from loading.
  Calibration back;
  std::string error;
  ASSERT_TRUE(calibration_from_json(text, &back, &error)) << error;
  ExpectSame(Example(), back);
}

// Outliers and saturated readings are columns of the samples; the JSON gives their input
// lines, which a user can look up, and the loader ignores them.
TEST(JsonTest, OutlierAndSaturatedLinesAreWritten) {
  FitSummary summary;
  summary.outlier_indices = {0, 2};
  summary.saturated_indices = {1};
  Samples samples;
  samples.raw = Eigen::Matrix3Xd::Zero(3, 3);
  samples.line_numbers = {5, 9, 12};
  const std::string text = to_json(Example(), &summary, nullptr, &samples);
  EXPECT_THAT(text, HasSubstr("\"outliers\": 2,\n    \"outlier_lines\": [5, 12]"));
  EXPECT_THAT(text, HasSubstr("\"saturated\": 1,\n    \"saturated_lines\": [9]"));
  Calibration back;
  std::string error;
  ASSERT_TRUE(calibration_from_json(text, &back, &error)) << error;
  ExpectSame(Example(), back);
  // Without the samples there are no lines to give.
  EXPECT_THAT(to_json(Example(), &summary), ::testing::Not(HasSubstr("outlier_lines")));
}

// OnPoorQuality::kWarn's sentences are written in order, and as an empty list when the
// fit has none, so that a reader of the JSON need not guess from the message.
TEST(JsonTest, WarningsAreWritten) {
  FitSummary summary;
  summary.status = FitStatus::kOk;
  summary.warnings = {"coverage 40 % is below the 50 % needed",
                      "predicted heading error 1.5 deg RMS exceeds the 1 deg limit"};
  const nlohmann::json json = nlohmann::json::parse(to_json(Example(), &summary));
  EXPECT_EQ(json["fit"]["warnings"], nlohmann::json(summary.warnings)) << json.dump(2);
  summary.warnings.clear();
  const nlohmann::json none = nlohmann::json::parse(to_json(Example(), &summary));
  ASSERT_TRUE(none["fit"].contains("warnings")) << none.dump(2);
  EXPECT_EQ(none["fit"]["warnings"], nlohmann::json::array());
  Calibration back;
  std::string error;
  ASSERT_TRUE(calibration_from_json(to_json(Example(), &summary), &back, &error))
      << error;
  ExpectSame(Example(), back);
}

// FitSummary::Gyroscope is written beside "gravity" (docs/json_format.md,
// "fit.gyroscope"), its bias as a 3-array, a non-finite figure as null; the defaults
// (not attempted) as they are, and the loader ignores it.
TEST(JsonTest, GyroscopeSectionIsWritten) {
  FitSummary summary;
  const nlohmann::json none = nlohmann::json::parse(to_json(Example(), &summary));
  ASSERT_TRUE(none["fit"].contains("gyroscope")) << none.dump(2);
  const nlohmann::json& unused = none["fit"]["gyroscope"];
  EXPECT_EQ(unused["attempted"], false);
  EXPECT_EQ(unused["used"], false);
  EXPECT_EQ(unused["status"], "");
  EXPECT_EQ(unused["bias_radps"], nlohmann::json::array({0.0, 0.0, 0.0}));
  summary.gyroscope.attempted = true;
  summary.gyroscope.used = true;
  summary.gyroscope.status = "ok";
  summary.gyroscope.reason = "used: it agrees with the magnitude-only fit";
  summary.gyroscope.pairs = 5400;
  summary.gyroscope.delay_ms = -10.7;
  summary.gyroscope.delay_sigma_ms = 0.2;
  summary.gyroscope.bias_radps = Eigen::Vector3d(0.01, -0.02, 0.005);
  summary.gyroscope.pair_residual_percent = 0.8;
  summary.gyroscope.shift_deg = 0.4;
  summary.gyroscope.shift_limit_deg = std::nan("");
  const std::string text = to_json(Example(), &summary);
  const nlohmann::json json = nlohmann::json::parse(text);
  const nlohmann::json& g = json["fit"]["gyroscope"];
  const std::vector<std::string> keys = {
      "attempted",      "used",           "status",
      "reason",         "pairs",          "delay_ms",
      "delay_sigma_ms", "bias_radps",     "pair_residual_percent",
      "shift_deg",      "shift_limit_deg"};
  std::vector<std::string> written;
  for (const auto& item : g.items()) written.push_back(item.key());
  std::sort(written.begin(), written.end());
  std::vector<std::string> sorted = keys;
  std::sort(sorted.begin(), sorted.end());
  EXPECT_EQ(written, sorted) << g.dump(2);
  EXPECT_EQ(g["attempted"], true);
  EXPECT_EQ(g["used"], true);
  EXPECT_EQ(g["status"], "ok");
  EXPECT_EQ(g["reason"], summary.gyroscope.reason);
  EXPECT_EQ(g["pairs"], 5400);
  EXPECT_EQ(g["delay_ms"], -10.7);
  EXPECT_EQ(g["delay_sigma_ms"], 0.2);
  EXPECT_EQ(g["bias_radps"], nlohmann::json::array({0.01, -0.02, 0.005}));
  EXPECT_EQ(g["pair_residual_percent"], 0.8);
  EXPECT_EQ(g["shift_deg"], 0.4);
  EXPECT_TRUE(g["shift_limit_deg"].is_null());
  // Written after "gravity", as the summary's sections are declared.
  EXPECT_LT(text.find("\"gravity\""), text.find("\"gyroscope\""));
  Calibration back;
  std::string error;
  ASSERT_TRUE(calibration_from_json(text, &back, &error)) << error;
  ExpectSame(Example(), back);
}

TEST(JsonTest, InvalidUtf8IsReplacedNotThrown) {
  ReadReport report;
  report.layout = "columns \xff\xfe";
  EXPECT_NO_THROW(to_json(Example(), nullptr, &report));
}

struct BadCase {
  std::string name;
  std::string text;
  std::string error;  // substring expected in the error
};

const char* kGood = R"({"format": "magcal-calibration/1", "offset": [1, 2, 3],
  "soft_iron": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "field_strength": 50})";

std::string With(const std::string& from, const std::string& to) {
  std::string text = kGood;
  const std::size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return text.replace(at, from.size(), to);
}

TEST(JsonTest, GoodExampleLoads) {
  Calibration c;
  std::string error;
  ASSERT_TRUE(calibration_from_json(kGood, &c, &error)) << error;
  EXPECT_EQ(c.offset, Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(c.field_strength, 50);
  EXPECT_EQ(c.raw_units, "");
}

TEST(JsonTest, BadCalibrationsNameTheField) {
  const std::vector<BadCase> cases = {
      {"empty", "", "not valid JSON"},
      {"truncated", std::string(kGood).substr(0, 40), "not valid JSON"},
      {"array", "[1, 2]", "top level must be an object"},
      {"no format", With(R"("format": "magcal-calibration/1",)", ""),
       "missing field 'format'"},
      {"format number", With(R"("magcal-calibration/1")", "1"),
       "'format' must be a string"},
      {"format v3", With("/1", "/3"),
       "'format' is 'magcal-calibration/3', expected 'magcal-calibration/1' or "
       "'magcal-calibration/2' (written by a newer magcal?)"},
      {"format other", With("magcal-calibration/1", "foo"),
       "expected 'magcal-calibration/1'"},
      {"no offset", With(R"("offset": [1, 2, 3],)", ""), "missing field 'offset'"},
      {"offset short", With("[1, 2, 3]", "[1, 2]"), "'offset' must be an array of 3"},
      {"offset string", With("[1, 2, 3]", R"([1, "2", 3])"),
       "'offset[1]' must be a number"},
      {"offset null", With("[1, 2, 3]", "[1, 2, null]"), "'offset[2]' must be a number"},
      {"offset huge", With("[1, 2, 3]", "[1e999, 2, 3]"),
       "number overflow parsing '1e999'"},
      {"no soft_iron", With(R"("soft_iron": [[1, 0, 0], [0, 1, 0], [0, 0, 1]],)", ""),
       "missing field 'soft_iron'"},
      {"soft_iron flat", With("[[1, 0, 0], [0, 1, 0], [0, 0, 1]]", "[1, 0, 0]"),
       "'soft_iron[0]' must be an array of 3"},
      {"soft_iron 2 rows",
       With("[[1, 0, 0], [0, 1, 0], [0, 0, 1]]", "[[1, 0, 0], [0, 1, 0]]"),
       "'soft_iron' must be a 3x3"},
      {"soft_iron bool", With("[0, 0, 1]]", "[0, 0, true]]"),
       "'soft_iron[2][2]' must be a number"},
      {"asymmetric", With("[[1, 0, 0]", "[[1, 0.5, 0]"), "soft_iron is not symmetric"},
      {"not positive definite", With("[0, 0, 1]]", "[0, 0, -1]]"),
       "soft_iron is not positive definite"},
      {"singular", With("[0, 0, 1]]", "[0, 0, 0]]"),
       "soft_iron is not positive definite"},
      {"zero",
       With("[[1, 0, 0], [0, 1, 0], [0, 0, 1]]", "[[0, 0, 0], [0, 0, 0], [0, 0, 0]]"),
       "soft_iron is zero"},
      {"no field", With(R"(, "field_strength": 50)", ""),
       "missing field 'field_strength'"},
      {"field zero", With(R"("field_strength": 50)", R"("field_strength": 0)"),
       "'field_strength' must be positive"},
      {"field negative", With(R"("field_strength": 50)", R"("field_strength": -3)"),
       "'field_strength' must be positive"},
      {"field string", With(R"("field_strength": 50)", R"("field_strength": "50")"),
       "'field_strength' must be a number"},
      {"units number",
       With(R"("field_strength": 50)", R"("field_strength": 50, "raw_units": 3)"),
       "'raw_units' must be a string"},
      {"deep", std::string(100000, '[') + std::string(100000, ']'), "nested more than"},
      {"too large", std::string(2u << 20, ' ') + kGood, "too large"},
  };
  for (const BadCase& c : cases) {
    Calibration out = Example();
    std::string error;
    EXPECT_FALSE(calibration_from_json(c.text, &out, &error)) << c.name;
    EXPECT_THAT(error, HasSubstr(c.error)) << c.name;
    ExpectSame(out, Example());  // untouched on failure
  }
}

TEST(JsonTest, AlignmentAndDipRoundTripAsVersion2) {
  const Calibration c = AlignedExample();
  const std::string text = to_json(c);
  EXPECT_THAT(text, HasSubstr("\"format\": \"magcal-calibration/2\""));
  EXPECT_THAT(text, HasSubstr("\"dip_source\": \"estimated\""));
  Calibration back;
  std::string error;
  ASSERT_TRUE(calibration_from_json(text, &back, &error)) << error;
  ExpectSame(c, back);  // bit for bit, alignment and dip included

  // Either one alone is version 2 too; each round-trips alone.
  Calibration only_dip = Example();
  only_dip.dip = Dip{-12.5, DipSource::kGiven};
  Calibration only_alignment = Example();
  only_alignment.alignment = c.alignment;
  for (const Calibration& one : {only_dip, only_alignment}) {
    const std::string written = to_json(one);
    EXPECT_THAT(written, HasSubstr("\"format\": \"magcal-calibration/2\""));
    ASSERT_TRUE(calibration_from_json(written, &back, &error)) << error;
    ExpectSame(one, back);
  }
}

// Without alignment and dip the file is version 1, byte for byte what a magcal that
// knows only version 1 wrote and reads: none of the new keys appear.
TEST(JsonTest, WithoutAlignmentOrDipItIsVersion1) {
  const std::string text = to_json(Example());
  EXPECT_THAT(text, HasSubstr("\"format\": \"magcal-calibration/1\""));
  for (const char* key : {"alignment", "dip_deg", "dip_source"}) {
    EXPECT_THAT(text, ::testing::Not(HasSubstr(key))) << key;
  }
  // A version 1 file loads with R = I and no dip.
  Calibration c = AlignedExample();
  std::string error;
  ASSERT_TRUE(calibration_from_json(kGood, &c, &error)) << error;
  EXPECT_FALSE(c.alignment.has_value());
  EXPECT_FALSE(c.dip.has_value());
  EXPECT_EQ(c.rotation(), Eigen::Matrix3d::Identity());
  // So does a version 2 file that has neither (hand-written, or by another tool).
  ASSERT_TRUE(calibration_from_json(With("/1", "/2"), &c, &error)) << error;
  EXPECT_FALSE(c.alignment.has_value());
}

TEST(JsonTest, BadAlignmentAndDipAreRefusedNamingTheField) {
  const std::string v2 = With("/1", "/2");
  const auto with_keys = [&v2](const std::string& keys) {
    return std::string(v2).insert(v2.rfind('}'), ", " + keys);
  };
  const std::string rotation = R"("alignment": [[0, 1, 0], [1, 0, 0], [0, 0, -1]])";
  const std::vector<BadCase> cases = {
      {"alignment in version 1",
       std::string(kGood).insert(std::string(kGood).rfind('}'), ", " + rotation),
       "field 'alignment' needs format 'magcal-calibration/2'"},
      {"dip in version 1",
       std::string(kGood).insert(std::string(kGood).rfind('}'),
                                 R"(, "dip_deg": 60, "dip_source": "given")"),
       "field 'dip_deg' needs format 'magcal-calibration/2'"},
      {"alignment not a matrix", with_keys(R"("alignment": [1, 0, 0])"),
       "field 'alignment[0]' must be an array of 3 numbers"},
      {"alignment string",
       with_keys(R"("alignment": [[1, 0, 0], [0, 1, "0"], [0, 0, 1]])"),
       "field 'alignment[1][2]' must be a number"},
      {"alignment scaled", with_keys(R"("alignment": [[2, 0, 0], [0, 2, 0], [0, 0, 2]])"),
       "invalid calibration: alignment is not a rotation: R^T R differs from the "
       "identity by 3"},
      {"alignment sheared",
       with_keys(R"("alignment": [[1, 0.001, 0], [0, 1, 0], [0, 0, 1]])"),
       "alignment is not a rotation: R^T R differs from the identity by 0.001 (at most "
       "1e-05)"},
      {"alignment reflection",
       with_keys(R"("alignment": [[0, 1, 0], [1, 0, 0], [0, 0, 1]])"),
       "alignment is not a rotation: its determinant is -1 (a reflection"},
      {"dip without source", with_keys(R"("dip_deg": 60)"),
       "field 'dip_source' is missing"},
      {"source without dip", with_keys(R"("dip_source": "given")"),
       "field 'dip_deg' is missing"},
      {"dip string", with_keys(R"("dip_deg": "60", "dip_source": "given")"),
       "field 'dip_deg' must be a number"},
      {"dip beyond 90", with_keys(R"("dip_deg": 91, "dip_source": "given")"),
       "field 'dip_deg' must be between -90 and 90 degrees"},
      {"dip source other", with_keys(R"("dip_deg": 60, "dip_source": "wmm")"),
       "field 'dip_source' is 'wmm', expected 'estimated' or 'given'"},
  };
  for (const BadCase& c : cases) {
    Calibration out = Example();
    std::string error;
    EXPECT_FALSE(calibration_from_json(c.text, &out, &error)) << c.name << "\n" << c.text;
    EXPECT_THAT(error, HasSubstr(c.error)) << c.name;
    ExpectSame(out, Example());  // untouched on failure
  }
  // The rotation the cases above perturb is accepted, and so is one written with 6
  // decimals (a hand-copied rotation), within Calibration::kAlignmentTolerance.
  Calibration c;
  std::string error;
  ASSERT_TRUE(calibration_from_json(with_keys(rotation), &c, &error)) << error;
  const std::string six_decimals =
      R"("alignment": [[0.999848, -0.017452, 0], [0.017452, 0.999848, 0], [0, 0, 1]])";
  ASSERT_TRUE(calibration_from_json(with_keys(six_decimals), &c, &error)) << error;
}

TEST(JsonTest, LoadCalibrationFromFile) {
  const std::string path =
      (std::filesystem::temp_directory_path() / "magcal_json_test_cal.json").string();
  {
    std::ofstream out(path);
    out << to_json(Example());
  }
  Calibration c;
  std::string error;
  ASSERT_TRUE(load_calibration(path, &c, &error)) << error;
  ExpectSame(c, Example());
  {
    std::ofstream out(path);
    out << With("[0, 0, 1]]", "[0, 0, -1]]");
  }
  EXPECT_FALSE(load_calibration(path, &c, &error));
  EXPECT_THAT(error,
              HasSubstr(path + ": invalid calibration: soft_iron is not positive"));
  std::remove(path.c_str());
  EXPECT_FALSE(load_calibration(path, &c, &error));
  EXPECT_THAT(error, HasSubstr("cannot open"));
  EXPECT_FALSE(
      load_calibration(std::filesystem::temp_directory_path().string(), &c, &error));
  EXPECT_THAT(error, HasSubstr("directory"));

  // A 2 MiB file is refused with its real size, not the 1 MiB + 1 bytes read of it.
  {
    std::ofstream out(path);
    out << std::string(2u << 20, ' ');
  }
  EXPECT_FALSE(load_calibration(path, &c, &error));
  EXPECT_THAT(error, HasSubstr("too large for a calibration (2097152 bytes, at most"));
  std::remove(path.c_str());
}

}  // namespace
}  // namespace magcal
