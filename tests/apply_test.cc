#include "magcal/apply.h"

#include <gtest/gtest.h>
#include <malloc.h>

#include <cmath>
#include <cstdio>
#include <sstream>
#include <streambuf>
#include <string>

#include "magcal/read.h"
#include "magcal/simulate.h"

namespace magcal {
namespace {

Calibration SomeCalibration() {
  Calibration calibration = thesis_truth();
  calibration.raw_units = "uT";
  calibration.field_units = "uT";
  return calibration;
}

std::string RawCsv(const Eigen::Matrix3Xd& raw, bool with_time) {
  std::string csv =
      with_time ? "t_s,mag_x_uT,mag_y_uT,mag_z_uT\n" : "mag_x_uT,mag_y_uT,mag_z_uT\n";
  char line[128];
  for (Eigen::Index i = 0; i < raw.cols(); ++i) {
    if (with_time) {
      std::snprintf(line, sizeof(line), "%.3f,", 0.01 * i);
      csv += line;
    }
    std::snprintf(line, sizeof(line), "%.6f,%.6f,%.6f\n", raw(0, i), raw(1, i),
                  raw(2, i));
    csv += line;
  }
  return csv;
}

TEST(ApplyCalibration, OutputReadsBackAsTheCalibratedSamples) {
  SimulationOptions simulation;
  simulation.truth = SomeCalibration();
  simulation.samples = 500;
  const Simulation data = simulate(simulation);
  const Calibration calibration = SomeCalibration();
  for (bool with_time : {false, true}) {
    std::istringstream input(RawCsv(data.raw, with_time));
    std::ostringstream output;
    const ReadReport report =
        apply_calibration(input, ReadOptions(), calibration, output);
    ASSERT_TRUE(report.ok()) << report.message;
    EXPECT_EQ(report.samples_kept, 500);

    const std::string text = output.str();
    EXPECT_EQ(text.substr(0, text.find('\n')), with_time
                                                   ? "line,t_s,mag_x_uT,mag_y_uT,mag_z_uT"
                                                   : "line,mag_x_uT,mag_y_uT,mag_z_uT");
    std::istringstream back(text);
    Samples samples;
    const ReadReport back_report = read_samples(back, ReadOptions(), &samples);
    ASSERT_TRUE(back_report.ok()) << back_report.message;
    ASSERT_EQ(samples.size(), 500);
    for (Eigen::Index i = 0; i < samples.size(); ++i) {
      // The input was printed with 6 decimals (rounding up to 5e-7 uT per axis), W is
      // near identity (|W| < 1.1), and the output keeps 9 significant digits of values
      // below 200 uT (1e-6 uT): 1e-5 uT bounds both with margin.
      const Eigen::Vector3d rounded_raw(std::round(data.raw(0, i) * 1e6) / 1e6,
                                        std::round(data.raw(1, i) * 1e6) / 1e6,
                                        std::round(data.raw(2, i) * 1e6) / 1e6);
      EXPECT_LT((samples.raw.col(i) - calibration.apply(rounded_raw)).norm(), 1e-5) << i;
    }
    if (with_time) {
      ASSERT_EQ(samples.time_s.size(), 500u);
      EXPECT_NEAR(samples.time_s[499], 4.99, 1e-9);
    }
  }
}

TEST(ApplyCalibration, SkipsMalformedLinesAndKeepsInputLineNumbers) {
  std::istringstream input("mx,my,mz\n1,2,3\nbroken\n4,5,6\n");
  std::ostringstream output;
  Calibration identity;
  const ReadReport report = apply_calibration(input, ReadOptions(), identity, output);
  ASSERT_TRUE(report.ok()) << report.message;
  EXPECT_EQ(report.lines_skipped, 1);
  EXPECT_EQ(output.str(), "line,mag_x,mag_y,mag_z\n2,1,2,3\n4,4,5,6\n");

  ReadOptions strict;
  strict.strict = true;
  std::istringstream again("mx,my,mz\n1,2,3\nbroken\n4,5,6\n");
  std::ostringstream strict_output;
  const ReadReport strict_report =
      apply_calibration(again, strict, identity, strict_output);
  EXPECT_EQ(strict_report.status, ReadReport::Status::kMalformed);
  EXPECT_NE(strict_report.message.find("line 3"), std::string::npos)
      << strict_report.message;
}

TEST(ApplyCalibration, RefusesInvalidCalibrationAndMissingInput) {
  Calibration bad;
  bad.soft_iron(0, 1) = 1.0;  // not symmetric
  std::istringstream input("1,2,3\n");
  std::ostringstream output;
  const ReadReport report = apply_calibration(input, ReadOptions(), bad, output);
  EXPECT_EQ(report.status, ReadReport::Status::kInvalidOptions);
  EXPECT_NE(report.message.find("symmetric"), std::string::npos) << report.message;
  EXPECT_TRUE(output.str().empty());

  const ReadReport missing =
      apply_calibration("/nonexistent/raw.csv", ReadOptions(), Calibration(), output);
  EXPECT_EQ(missing.status, ReadReport::Status::kIoError);
  EXPECT_NE(missing.message.find("/nonexistent/raw.csv"), std::string::npos);
}

// A calibration fitted on uT data must not be applied to a log in gauss: the numbers
// would be 100 times off and the output header would still say uT.
TEST(ApplyCalibration, RefusesInputInOtherUnits) {
  const Calibration calibration = SomeCalibration();  // raw_units "uT"
  std::istringstream gauss("mag_x_gauss,mag_y_gauss,mag_z_gauss\n0.1,0.2,0.3\n");
  std::ostringstream output;
  const ReadReport report = apply_calibration(gauss, ReadOptions(), calibration, output);
  EXPECT_FALSE(report.ok());
  EXPECT_NE(report.message.find("'uT'"), std::string::npos) << report.message;
  EXPECT_NE(report.message.find("'gauss'"), std::string::npos) << report.message;
  EXPECT_TRUE(output.str().empty()) << output.str();

  // Unknown units on either side: applied, with a warning when only the calibration
  // knows them.
  std::istringstream unknown("mx,my,mz\n1,2,3\n");
  std::ostringstream unknown_output;
  const ReadReport unknown_report =
      apply_calibration(unknown, ReadOptions(), calibration, unknown_output);
  ASSERT_TRUE(unknown_report.ok()) << unknown_report.message;
  EXPECT_NE(unknown_report.message.find("uT"), std::string::npos)
      << unknown_report.message;
  EXPECT_NE(unknown_output.str().find("\n2,"), std::string::npos);
  Calibration no_units = calibration;
  no_units.raw_units.clear();
  std::istringstream gauss_again("mag_x_gauss,mag_y_gauss,mag_z_gauss\n0.1,0.2,0.3\n");
  std::ostringstream no_units_output;
  EXPECT_TRUE(
      apply_calibration(gauss_again, ReadOptions(), no_units, no_units_output).ok());
}

// A valid calibration applied to a huge raw value (allowed by a raised max_abs_value)
// can still overflow double: the row is refused with its input line, never written as
// inf.
TEST(ApplyCalibration, RefusesANonFiniteRowNamingTheLine) {
  Calibration calibration;
  calibration.soft_iron *= 1e40;
  ReadOptions options;
  options.max_abs_value = 1e300;
  std::istringstream input("mx,my,mz\n1,2,3\n1e300,0,0\n4,5,6\n");
  std::ostringstream output;
  const ReadReport report = apply_calibration(input, options, calibration, output);
  EXPECT_FALSE(report.ok());
  EXPECT_NE(report.message.find("line 3"), std::string::npos) << report.message;
  EXPECT_EQ(output.str().find("inf"), std::string::npos) << output.str();
}

TEST(ApplyCalibration, ReportsAnOutputThatCannotBeWritten) {
  std::istringstream input("1,2,3\n4,5,6\n");
  std::ostringstream output;
  output.setstate(std::ios::badbit);
  const ReadReport report =
      apply_calibration(input, ReadOptions(), Calibration(), output);
  EXPECT_EQ(report.status, ReadReport::Status::kIoError);
  EXPECT_NE(report.message.find("cannot write"), std::string::npos) << report.message;
}

// An input of `lines` CSV lines made on demand, holding no more than one line. Each time
// it makes a line it records the heap in use and how far the output has got.
class GeneratedInput : public std::streambuf {
 public:
  GeneratedInput(std::int64_t lines, const std::int64_t* lines_written)
      : lines_(lines), lines_written_(lines_written) {}
  std::int64_t max_heap_bytes() const { return max_heap_bytes_; }
  std::int64_t max_lag() const { return max_lag_; }

 protected:
  int_type underflow() override {
    if (next_ >= lines_) return traits_type::eof();
    if (next_ % 10000 == 0) {
      max_heap_bytes_ = std::max<std::int64_t>(
          max_heap_bytes_, static_cast<std::int64_t>(mallinfo2().uordblks));
    }
    max_lag_ = std::max(max_lag_, next_ - *lines_written_);
    const double angle = 0.001 * next_;
    const int length =
        std::snprintf(line_, sizeof(line_), "%.6f,%.6f,%.6f\n", 40 * std::cos(angle),
                      40 * std::sin(angle), 10 * std::cos(3 * angle));
    ++next_;
    setg(line_, line_, line_ + length);
    return traits_type::to_int_type(line_[0]);
  }

 private:
  std::int64_t lines_;
  const std::int64_t* lines_written_;
  std::int64_t next_ = 0;
  char line_[96];
  std::int64_t max_heap_bytes_ = 0;
  std::int64_t max_lag_ = 0;
};

// Counts newlines written, keeps nothing.
class CountingOutput : public std::streambuf {
 public:
  std::int64_t lines = 0;

 protected:
  int_type overflow(int_type c) override {
    if (c == '\n') ++lines;
    return c;
  }
  std::streamsize xsputn(const char* s, std::streamsize n) override {
    for (std::streamsize i = 0; i < n; ++i) lines += s[i] == '\n';
    return n;
  }
};

TEST(ApplyCalibration, StreamsAMillionLinesInBoundedMemory) {
  constexpr std::int64_t kLines = 1000000;
  CountingOutput sink;
  std::ostream output(&sink);
  GeneratedInput source(kLines, &sink.lines);
  std::istream input(&source);
  const std::int64_t heap_before = static_cast<std::int64_t>(mallinfo2().uordblks);
  const ReadReport report =
      apply_calibration(input, ReadOptions(), SomeCalibration(), output);
  ASSERT_TRUE(report.ok()) << report.message;
  EXPECT_EQ(report.samples_kept, kLines);
  EXPECT_EQ(sink.lines, kLines + 1);  // and the header
  // Collecting the samples would hold 10^6 x (3 doubles + a line number) = 32 MB; the
  // reader's 64 KiB buffer and one line are all streaming needs. 4 MB separates the two.
  EXPECT_LT(source.max_heap_bytes() - heap_before, 4 << 20);
  // Output follows input within one 64 KiB read buffer (about 2000 lines of 30 bytes).
  EXPECT_LT(source.max_lag(), 5000);
}

}  // namespace
}  // namespace magcal
