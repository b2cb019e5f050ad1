// The firmware main loop (bring-up, retries, sampling, errors, commands, output) against
// the simulated MPU-9250/AK8963, with lines checked by the library's own parsers.
#include "streamer.h"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "magcal/fit.h"
#include "magcal/protocol.h"
#include "magcal/read.h"
#include "magcal/simulate.h"
#include "sim_flash.h"
#include "sim_mpu9250.h"
#include "uncertainty.h"

namespace magcal::firmware_test {
namespace {

// Lines carry two decimals: rounding to 0.01 uT errs by at most 0.005 uT. Float
// arithmetic on values below 100 uT adds < 1e-4 uT. So a value read back from a line is
// within 0.0051 uT of the double-precision truth of what the device measured, inside the
// 0.01 uT the protocol promises.
constexpr double kLineTolerance_uT = 0.0051;

struct Line {
  std::uint64_t t_ms;
  std::string text;  // with its "\r\n"
};

bool StartsWith(const std::string& text, const std::string& prefix) {
  return text.compare(0, prefix.size(), prefix) == 0;
}

magcal_line_kind Parse(const std::string& text, magcal_sample* sample) {
  std::string body = text;
  while (!body.empty() && (body.back() == '\n' || body.back() == '\r')) body.pop_back();
  return magcal_protocol_parse(body.data(), body.size(), sample);
}

bool IsSample(const Line& line) {
  magcal_sample sample;
  return Parse(line.text, &sample) == MAGCAL_LINE_SAMPLE;
}

// An $IMU line (protocol 3): the accelerometer and gyroscope of the next sample.
bool IsInertial(const Line& line) {
  magcal_sample sample;
  return Parse(line.text, &sample) == MAGCAL_LINE_INERTIAL;
}

class Harness {
 public:
  explicit Harness(const StreamerSettings& settings = kDefaultStreamerSettings,
                   const FirmwareCalibration* calibration = &kCompiledCalibration) {
    streamer_init(&streamer, sim.bus(), calibration, &settings,
                  static_cast<std::uint32_t>(sim.now_ms()));
  }

  // Steps the streamer once per simulated ms for `duration_ms`, collecting its lines.
  std::vector<Line> Run(std::uint64_t duration_ms) {
    std::vector<Line> lines;
    const std::uint64_t end = sim.now_ms() + duration_ms;
    char buffer[STREAMER_LINE_CAPACITY];
    while (sim.now_ms() < end) {
      // A step writes at most one line; a calibration result is five, plus a sample.
      for (int i = 0; i < 8; ++i) {
        const std::uint64_t t = sim.now_ms();
        const std::size_t length = streamer_step(&streamer, static_cast<std::uint32_t>(t),
                                                 buffer, sizeof buffer);
        if (length == 0) break;
        EXPECT_EQ(std::string(buffer).size(), length);
        EXPECT_LE(length, static_cast<std::size_t>(MAGCAL_PROTOCOL_MAX_LINE) + 2);
        lines.push_back({t, std::string(buffer, length)});
      }
      sim.advance_ms(1);
    }
    return lines;
  }

  // What the device measures for the sim's field: whole counts from the AK8963, adjusted
  // and scaled by the datasheet formula in double. Call after bring-up (16-bit mode).
  std::array<double, 3> MeasuredField_uT() const {
    EXPECT_EQ(sim.cntl1(), 0x16) << "the sensor is not in 16-bit continuous mode 2";
    const auto counts = sim.expected_counts();
    std::array<double, 3> field{};
    for (int axis = 0; axis < 3; ++axis) {
      field[axis] = counts[axis] * ((sim.asa[axis] - 128.0) / 256.0 + 1.0) * 0.15;
    }
    return field;
  }

  SimMpu9250 sim;
  Streamer streamer;
};

std::vector<Line> SampleLines(const std::vector<Line>& lines) {
  std::vector<Line> samples;
  for (const Line& line : lines) {
    if (IsSample(line)) samples.push_back(line);
  }
  return samples;
}

std::vector<Line> WithPrefix(const std::vector<Line>& lines, const std::string& prefix) {
  std::vector<Line> found;
  for (const Line& line : lines) {
    if (StartsWith(line.text, prefix)) found.push_back(line);
  }
  return found;
}

void ExpectSampleNear(const std::string& text, const std::array<double, 3>& expected_uT) {
  magcal_sample sample;
  ASSERT_EQ(Parse(text, &sample), MAGCAL_LINE_SAMPLE) << text;
  EXPECT_NEAR(sample.x, expected_uT[0], kLineTolerance_uT) << text;
  EXPECT_NEAR(sample.y, expected_uT[1], kLineTolerance_uT) << text;
  EXPECT_NEAR(sample.z, expected_uT[2], kLineTolerance_uT) << text;
}

TEST(StreamerTest, AnnouncesTheSensorThenStreamsAt100Hz) {
  Harness h;
  const std::vector<Line> lines = h.Run(11000);
  ASSERT_FALSE(lines.empty());
  EXPECT_EQ(lines.front().text,
            "# magcal firmware: MPU-9250 WHO_AM_I 0x71, AK8963 ASA 176 177 165; 100 Hz, "
            "framed + imu, raw uT; protocol 3\r\n");
  std::vector<Line> steady;
  for (const Line& line : SampleLines(lines)) {
    if (line.t_ms >= 1000 && line.t_ms < 11000) steady.push_back(line);
  }
  // 10 s at 100 Hz. The sample clock and the AK8963's own 10 ms grid run at the same rate
  // here, so there is no slip: exactly 1000, give or take the window edge.
  EXPECT_NEAR(static_cast<double>(steady.size()), 1000.0, 1.0);
  EXPECT_EQ(h.streamer.counters.overruns, 0u);
  EXPECT_EQ(WithPrefix(lines, "# error").size(), 0u);
}

TEST(StreamerTest, FramedLinesCountUpAndCarryTheMeasuredField) {
  Harness h;
  const std::vector<Line> samples = SampleLines(h.Run(2000));
  ASSERT_GT(samples.size(), 150u);
  for (std::size_t i = 0; i < samples.size(); ++i) {
    magcal_sample sample;
    ASSERT_EQ(Parse(samples[i].text, &sample), MAGCAL_LINE_SAMPLE);
    EXPECT_EQ(sample.has_seq, 1);
    EXPECT_EQ(sample.seq, i);
    ExpectSampleNear(samples[i].text, h.MeasuredField_uT());
  }
}

TEST(StreamerTest, PlainLinesReadBackByTheLibraryReaderWithin0_01uT) {
  StreamerSettings settings = kDefaultStreamerSettings;
  settings.framed = 0;
  Harness h(settings);
  h.sim.field_uT = {-31.337, 12.004, -47.125};
  std::ostringstream log;
  log << "MagX,MagY,MagZ\n";  // the thesis's header
  std::size_t count = 0;
  for (const Line& line : h.Run(1000)) {
    if (!IsSample(line)) continue;
    log << line.text;
    ++count;
  }
  ASSERT_GT(count, 50u);
  std::istringstream input(log.str());
  Samples samples;
  const ReadReport report = read_samples(input, ReadOptions{}, &samples);
  ASSERT_TRUE(report.ok()) << report.message;
  ASSERT_EQ(samples.size(), static_cast<std::int64_t>(count));
  const auto expected = h.MeasuredField_uT();
  for (std::int64_t i = 0; i < samples.size(); ++i) {
    for (int axis = 0; axis < 3; ++axis) {
      EXPECT_NEAR(samples.raw(axis, i), expected[axis], kLineTolerance_uT);
    }
  }
}

TEST(StreamerTest, MissingImuGivesPeriodicErrorsBlinkCodeAndRecovers) {
  Harness h;
  h.sim.imu_present = false;
  const std::vector<Line> lines = h.Run(3500);
  const std::vector<Line> errors = WithPrefix(lines, "# error: ");
  ASSERT_EQ(errors.size(), 4u);  // t = 0, 1000, 2000, 3000 ms: retry_period_ms apart
  for (std::size_t i = 0; i < errors.size(); ++i) {
    EXPECT_EQ(errors[i].t_ms, 1000 * i);
    EXPECT_TRUE(StartsWith(errors[i].text,
                           "# error: MPU-9250 not answering at 0x68 (no ACK from the "
                           "address); check power, p28/p27, pull-ups; retry "))
        << errors[i].text;
  }
  EXPECT_TRUE(SampleLines(lines).empty());
  EXPECT_EQ(h.streamer.error, STREAMER_ERROR_IMU_MISSING);
  EXPECT_EQ(h.sim.recover_calls, 3);  // before each retry

  h.sim.imu_present = true;
  const std::vector<Line> later = h.Run(1500);
  EXPECT_EQ(WithPrefix(later, "# magcal firmware:").size(), 1u);
  EXPECT_GT(SampleLines(later).size(), 40u);
  EXPECT_EQ(h.streamer.error, STREAMER_ERROR_NONE);
}

// Counts LED flashes (off->on edges) over one blink cycle starting at the cycle's start.
int FlashesPerCycle(const Streamer& streamer, int flashes_expected) {
  const std::uint32_t cycle_ms =
      static_cast<std::uint32_t>(flashes_expected) * 500u + 1500u;
  const std::uint32_t start = 100u * cycle_ms;
  int flashes = 0;
  int previous = 0;
  for (std::uint32_t t = start; t < start + cycle_ms; ++t) {
    const int on = streamer_led(&streamer, t);
    if (on && !previous) ++flashes;
    previous = on;
  }
  return flashes;
}

TEST(StreamerTest, WrongIdsAndMissingMagnetometerNameTheProblem) {
  struct Case {
    const char* name;
    void (*setup)(SimMpu9250&);
    const char* message;
    StreamerError error;
  };
  const Case cases[] = {
      {"MPU-6050", [](SimMpu9250& s) { s.who_am_i = 0x68; },
       "# error: MPU-9250 WHO_AM_I is 0x68, expected 0x71 or 0x73; not an MPU-9250?; "
       "retry 1\r\n",
       STREAMER_ERROR_IMU_WRONG_ID},
      {"no AK8963", [](SimMpu9250& s) { s.mag_present = false; },
       "# error: AK8963 not answering at 0x0C after BYPASS_EN (no ACK from the address); "
       "retry 1\r\n",
       STREAMER_ERROR_MAG_MISSING},
      {"wrong WIA", [](SimMpu9250& s) { s.wia = 0x00; },
       "# error: AK8963 WIA is 0x00, expected 0x48; an MPU-6500 has no magnetometer; "
       "retry 1\r\n",
       STREAMER_ERROR_MAG_WRONG_ID},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    Harness h;
    c.setup(h.sim);
    const std::vector<Line> lines = h.Run(500);
    ASSERT_EQ(lines.size(), 1u);
    EXPECT_EQ(lines[0].text, c.message);
    EXPECT_EQ(h.streamer.error, c.error);
    EXPECT_EQ(FlashesPerCycle(h.streamer, c.error), static_cast<int>(c.error));
  }
}

TEST(StreamerTest, StuckBusAtBootIsRecoveredWithNineClocksAndStop) {
  Harness h;
  h.sim.stuck = true;
  const std::vector<Line> lines = h.Run(1500);
  const std::vector<Line> errors = WithPrefix(lines, "# error: ");
  ASSERT_EQ(errors.size(), 1u);
  EXPECT_NE(errors[0].text.find("bus timeout"), std::string::npos) << errors[0].text;
  EXPECT_EQ(h.sim.recover_calls, 1);
  EXPECT_EQ(WithPrefix(lines, "# magcal firmware:").size(), 1u);
  EXPECT_GT(SampleLines(lines).size(), 30u);
}

TEST(StreamerTest, BusStuckWhileStreamingRestartsAfterThreeFailures) {
  Harness h;
  ASSERT_FALSE(SampleLines(h.Run(500)).empty());
  h.sim.stuck = true;
  const std::vector<Line> lines = h.Run(1000);
  const std::vector<Line> errors =
      WithPrefix(lines, "# error: AK8963 reads keep failing");
  ASSERT_EQ(errors.size(), 1u);
  EXPECT_EQ(h.streamer.counters.read_failures,
            kDefaultStreamerSettings.max_read_failures);
  EXPECT_EQ(h.sim.recover_calls, 1);
  EXPECT_EQ(WithPrefix(lines, "# magcal firmware:").size(), 1u);
  // At most 100 ms lost: three polls, the restart (~105 ms), then the stream resumes.
  EXPECT_GT(SampleLines(lines).size(), 85u);
}

TEST(StreamerTest, OverflowDropsSamplesCountsThemAndWarnsOncePerSecond) {
  Harness h;
  ASSERT_FALSE(SampleLines(h.Run(500)).empty());
  h.sim.field_uT = {4000.0, 600.0, 400.0};  // 5000 uT >= 4912: HOFL
  const std::vector<Line> lines = h.Run(2000);
  EXPECT_TRUE(SampleLines(lines).empty());
  const std::vector<Line> warnings = WithPrefix(lines, "# warning: magnetic overflow");
  ASSERT_EQ(warnings.size(), 2u);  // retry_period_ms apart
  EXPECT_EQ(warnings[1].t_ms - warnings[0].t_ms, 1000u);
  // One sample per 10 ms for 2 s, the edge sample either way.
  EXPECT_NEAR(static_cast<double>(h.streamer.counters.overflows), 200.0, 1.0);

  h.sim.field_uT = {10.0, 20.0, 30.0};
  EXPECT_NEAR(static_cast<double>(SampleLines(h.Run(1000)).size()), 100.0, 1.0);
}

TEST(StreamerTest, SilentMagnetometerIsRestarted) {
  Harness h;
  ASSERT_FALSE(SampleLines(h.Run(500)).empty());
  h.sim.mag_frozen = true;
  std::vector<Line> lines = h.Run(100);
  const std::vector<Line> errors =
      WithPrefix(lines, "# error: AK8963 gives no new sample (ST1.DRDY stays clear)");
  ASSERT_EQ(errors.size(), 1u);
  h.sim.mag_frozen = false;
  lines = h.Run(1000);
  EXPECT_GT(SampleLines(lines).size(), 80u);
}

TEST(StreamerTest, CalibratedOutputAppliesTheModel) {
  FirmwareCalibration calibration = {
      {21.5f, -30.25f, 12.0f},
      {{1.1f, 0.05f, -0.02f}, {0.05f, 0.9f, 0.03f}, {-0.02f, 0.03f, 1.0f}},
      45.0f};
  StreamerSettings settings = kDefaultStreamerSettings;
  settings.calibrated = 1;
  Harness h(settings, &calibration);
  const std::vector<Line> lines = h.Run(500);
  const auto m = h.MeasuredField_uT();  // after bring-up: 16-bit mode
  std::array<double, 3> expected{};
  for (int row = 0; row < 3; ++row) {
    for (int col = 0; col < 3; ++col) {
      expected[row] +=
          calibration.soft_iron[row][col] * (m[col] - calibration.offset[col]);
    }
  }
  EXPECT_NE(lines.front().text.find("calibrated uT"), std::string::npos);
  const std::vector<Line> samples = SampleLines(lines);
  ASSERT_FALSE(samples.empty());
  for (const Line& line : samples) ExpectSampleNear(line.text, expected);

  // 'c' switches back to raw.
  streamer_command(&h.streamer, 'c');
  const std::vector<Line> raw = h.Run(500);
  ASSERT_FALSE(raw.empty());
  EXPECT_EQ(raw.front().text, "# calibrated output off: raw uT\r\n");
  const std::vector<Line> raw_samples = SampleLines(raw);
  ASSERT_FALSE(raw_samples.empty());
  for (const Line& line : raw_samples) ExpectSampleNear(line.text, m);
}

TEST(StreamerTest, CommandsToggleFormatAndReportStatus) {
  Harness h;
  ASSERT_FALSE(SampleLines(h.Run(300)).empty());

  streamer_command(&h.streamer, 'f');
  std::vector<Line> lines = h.Run(100);
  ASSERT_FALSE(lines.empty());
  EXPECT_EQ(lines.front().text, "# plain lines: x,y,z\r\n");
  for (const Line& line : SampleLines(lines)) {
    magcal_sample sample;
    Parse(line.text, &sample);
    EXPECT_EQ(sample.has_seq, 0) << line.text;
  }

  streamer_command(&h.streamer, '?');
  lines = h.Run(1);
  ASSERT_GE(lines.size(), 2u);
  EXPECT_TRUE(StartsWith(lines[0].text, "# status: streaming, plain, raw; samples "))
      << lines[0].text;
  EXPECT_EQ(lines[1].text,
            "# dropped: overflows 0, overruns 0, read failures 0, unformattable 0\r\n");

  streamer_command(&h.streamer, '\n');  // ignored
  streamer_command(&h.streamer, 'x');
  lines = h.Run(1);
  ASSERT_FALSE(lines.empty());
  EXPECT_TRUE(StartsWith(lines.front().text, "# unknown command")) << lines.front().text;

  streamer_command(&h.streamer, 'r');
  lines = h.Run(300);
  EXPECT_EQ(WithPrefix(lines, "# restarting").size(), 1u);
  EXPECT_EQ(WithPrefix(lines, "# magcal firmware:").size(), 1u);
  EXPECT_GT(SampleLines(lines).size(), 15u);
}

TEST(StreamerTest, NoCalibrationMeansRawOutputAndSaysSo) {
  StreamerSettings settings = kDefaultStreamerSettings;
  settings.calibrated = 1;
  Harness h(settings, nullptr);
  EXPECT_EQ(h.streamer.settings.calibrated, 0);
  streamer_command(&h.streamer, 'c');
  const std::vector<Line> lines = h.Run(1);
  ASSERT_FALSE(lines.empty());
  EXPECT_EQ(lines.front().text, "# no calibration compiled in\r\n");
}

// The firmware's main.c passes calibration_compiled(). Built without
// MAGCAL_FIRMWARE_CALIBRATION (as this host library is), that is no calibration: the
// example's illustrative numbers must never be applied to a real sensor, and `c` says so.
TEST(StreamerTest, DefaultBuildHasNoCalibrationCompiledIn) {
  EXPECT_EQ(calibration_compiled(), nullptr);
  Harness h(kDefaultStreamerSettings, calibration_compiled());
  streamer_command(&h.streamer, 'c');
  const std::vector<Line> lines = h.Run(1);
  ASSERT_FALSE(lines.empty());
  EXPECT_EQ(lines.front().text, "# no calibration compiled in\r\n");
  EXPECT_EQ(h.streamer.settings.calibrated, 0);
}

TEST(StreamerTest, LedBlinksOncePerSecondWhileStreaming) {
  Harness h;
  h.Run(200);
  ASSERT_TRUE(h.streamer.running);
  int on_ms = 0;
  for (std::uint32_t t = 5000; t < 6000; ++t) on_ms += streamer_led(&h.streamer, t);
  EXPECT_EQ(on_ms, 50);
}

TEST(StreamerTest, LongestMessagesFitWhole) {
  // Counters at their largest: every message must still end with its last number,
  // not be cut at MAGCAL_PROTOCOL_MAX_LINE (Run() checks the limit itself).
  constexpr std::uint32_t kMax = 4294967295u;
  Harness h;
  h.sim.imu_present = false;
  h.streamer.counters.attempts = kMax - 1;
  std::vector<Line> lines = h.Run(1);
  ASSERT_EQ(lines.size(), 1u);
  EXPECT_NE(lines[0].text.find("; retry 4294967295\r\n"), std::string::npos)
      << lines[0].text;

  StreamerCounters& c = h.streamer.counters;
  c.samples = c.overflows = c.overruns = c.read_failures = c.not_formatted = kMax;
  c.attempts = c.recoveries = kMax;
  h.streamer.settings.calibrated = 1;
  streamer_command(&h.streamer, '?');
  lines = h.Run(1);
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_NE(lines[0].text.find("bus recoveries 4294967295\r\n"), std::string::npos)
      << lines[0].text;
  EXPECT_NE(lines[1].text.find("unformattable 4294967295\r\n"), std::string::npos)
      << lines[1].text;
}

TEST(StreamerTest, EveryLineFitsTheProtocolLimit) {
  // Worst cases: a large framed sample with a ten-digit sequence number, and the longest
  // messages; Run() checks every line's length.
  Harness h;
  h.streamer.seq = 4294967290u;
  h.sim.field_uT = {-1600.0, -1600.0, -1600.0};
  const std::vector<Line> lines = h.Run(200);
  EXPECT_FALSE(SampleLines(lines).empty());
  streamer_command(&h.streamer, '?');
  h.Run(1);
  Harness missing;
  missing.sim.mag_present = false;
  EXPECT_EQ(missing.Run(10).size(), 1u);
}

// ---- The accelerometer and gyroscope (protocol 3: the $IMU line) ----------------------

magcal_inertial ParseInertial(const std::string& text) {
  std::string body = text;
  while (!body.empty() && (body.back() == '\n' || body.back() == '\r')) body.pop_back();
  magcal_inertial inertial{};
  EXPECT_EQ(magcal_protocol_parse_inertial(body.data(), body.size(), &inertial),
            MAGCAL_LINE_INERTIAL)
      << text;
  return inertial;
}

std::size_t CountInertial(const std::vector<Line>& lines) {
  std::size_t count = 0;
  for (const Line& line : lines) count += IsInertial(line) ? 1 : 0;
  return count;
}

TEST(StreamerInertialTest, EachMagLineFollowsItsImuLineWithTheMeasuredValues) {
  Harness h;
  h.sim.accel_mps2 = {1.25, -0.75, 9.5};  // the accelerometer's frame
  h.sim.gyro_radps = {0.0125, -0.25, 1.5};
  const std::vector<Line> lines = h.Run(2000);
  // What the device measures: whole counts at +-4 g and +-500 deg/s, scaled in double,
  // then turned into the AK8963's axes: (y, x, -z).
  const auto a = h.sim.expected_accel_counts();
  const auto g = h.sim.expected_gyro_counts();
  const double mps2 = 9.80665 / 8192.0, radps = 3.14159265358979323846 / 180.0 / 65.5;
  const std::array<double, 3> accel = {a[1] * mps2, a[0] * mps2, -a[2] * mps2};
  const std::array<double, 3> gyro = {g[1] * radps, g[0] * radps, -g[2] * radps};
  // The sim's counts follow the ranges the driver configured: at any other range than
  // +-4 g and +-500 deg/s these would be off by a factor of 2 or more.
  EXPECT_NEAR(accel[2], -9.5, mps2);
  EXPECT_NEAR(gyro[1], 0.0125, radps);
  std::size_t pairs = 0;
  for (std::size_t i = 0; i < lines.size(); ++i) {
    if (!IsSample(lines[i])) continue;
    ASSERT_GT(i, 0u);
    ASSERT_TRUE(IsInertial(lines[i - 1])) << lines[i - 1].text << lines[i].text;
    magcal_sample sample;
    Parse(lines[i].text, &sample);
    const magcal_inertial inertial = ParseInertial(lines[i - 1].text);
    EXPECT_EQ(inertial.seq, sample.seq);
    EXPECT_EQ(lines[i - 1].t_ms, lines[i].t_ms);  // sent together, nothing between
    for (int axis = 0; axis < 3; ++axis) {
      // 3 and 4 decimals: within half a unit of the last, plus float arithmetic.
      EXPECT_NEAR(inertial.accel[axis], accel[axis], 0.5e-3 + 1e-5) << lines[i - 1].text;
      EXPECT_NEAR(inertial.gyro[axis], gyro[axis], 0.5e-4 + 1e-6) << lines[i - 1].text;
    }
    ++pairs;
  }
  EXPECT_GT(pairs, 150u);
  EXPECT_EQ(CountInertial(lines), pairs);
}

TEST(StreamerInertialTest, IToggleAndPlainLinesLeaveThemOut) {
  Harness h;
  ASSERT_FALSE(SampleLines(h.Run(300)).empty());
  streamer_command(&h.streamer, 'i');
  std::vector<Line> lines = h.Run(200);
  ASSERT_FALSE(lines.empty());
  EXPECT_EQ(lines.front().text, "# imu lines off: $MAG only\r\n");
  EXPECT_GT(SampleLines(lines).size(), 15u);
  EXPECT_EQ(CountInertial(lines), 0u);
  streamer_command(&h.streamer, '?');
  lines = h.Run(1);
  ASSERT_FALSE(lines.empty());
  EXPECT_TRUE(StartsWith(lines[0].text, "# status: streaming, framed, raw;"))
      << lines[0].text;

  streamer_command(&h.streamer, 'i');
  lines = h.Run(200);
  ASSERT_FALSE(lines.empty());
  EXPECT_EQ(lines.front().text,
            "# imu lines on: $IMU,seq,ax,ay,az,gx,gy,gz*HH before each $MAG\r\n");
  EXPECT_EQ(CountInertial(lines), SampleLines(lines).size());
  streamer_command(&h.streamer, '?');
  lines = h.Run(1);
  ASSERT_FALSE(lines.empty());
  EXPECT_TRUE(StartsWith(lines[0].text, "# status: streaming, framed + imu, raw;"))
      << lines[0].text;

  streamer_command(&h.streamer, 'f');  // plain lines have no seq to pair with
  lines = h.Run(200);
  EXPECT_GT(SampleLines(lines).size(), 15u);
  EXPECT_EQ(CountInertial(lines), 0u);
}

TEST(StreamerInertialTest, AFailedImuReadSendsTheSampleWithoutIt) {
  Harness h;
  ASSERT_FALSE(SampleLines(h.Run(300)).empty());
  const std::uint32_t failures = h.streamer.counters.read_failures;
  h.sim.failing_inertial_reads = 2;
  const std::vector<Line> lines = h.Run(500);
  EXPECT_EQ(h.streamer.counters.read_failures, failures + 2);
  const std::vector<Line> samples = SampleLines(lines);
  ASSERT_GT(samples.size(), 40u);
  EXPECT_EQ(CountInertial(lines) + 2, samples.size());
  // No sample lost, no restart: the sequence runs on.
  magcal_sample first, last;
  Parse(samples.front().text, &first);
  Parse(samples.back().text, &last);
  EXPECT_EQ(last.seq - first.seq + 1, samples.size());
  EXPECT_TRUE(WithPrefix(lines, "# ").empty());
}

// ---- The on-device calibration (protocol 2: s, e, z, g and the $CAL lines) -----------

// A streamer with the on-device calibration attached, on a simulated flash that outlives
// it (a reset builds a new streamer on the same flash).
class CalHarness : public Harness {
 public:
  explicit CalHarness(SimFlash* flash, const FirmwareCalibration* compiled = nullptr)
      : Harness(kDefaultStreamerSettings, compiled), calrun(std::make_unique<Calrun>()) {
    calrun_init(calrun.get(), &kDefaultCalrunSettings, flash->flash(),
                &kDefaultCalstoreLayout, compiled);
    streamer_set_calrun(&streamer, calrun.get());
  }

  // Runs while the device turns through `raw` (one sample per 10 ms, uT, AK8963 frame).
  std::vector<Line> Turn(const Eigen::Matrix3Xd& raw) {
    std::vector<Line> lines;
    for (Eigen::Index i = 0; i < raw.cols(); ++i) {
      sim.field_uT = {raw(0, i), raw(1, i), raw(2, i)};
      const std::vector<Line> more = Run(10);
      lines.insert(lines.end(), more.begin(), more.end());
    }
    return lines;
  }

  // The messages and $CAL lines a command answers with (sample and $IMU lines left out).
  std::vector<Line> Command(char command) {
    streamer_command(&streamer, command);
    std::vector<Line> answer;
    for (const Line& line : Run(1)) {
      if (!IsSample(line) && !IsInertial(line)) answer.push_back(line);
    }
    return answer;
  }

  std::unique_ptr<Calrun> calrun;
};

magcal_cal_line ParseCal(const std::string& text) {
  std::string body = text;
  while (!body.empty() && (body.back() == '\n' || body.back() == '\r')) body.pop_back();
  magcal_cal_line line{};
  EXPECT_EQ(magcal_protocol_parse_calibration(body.data(), body.size(), &line),
            MAGCAL_LINE_CALIBRATION)
      << text;
  return line;
}

// The calibration in a $CALB and a $CALW line.
Calibration FromLines(const std::string& offset, const std::string& soft_iron) {
  const magcal_cal_line b = ParseCal(offset), w = ParseCal(soft_iron);
  EXPECT_EQ(b.type, MAGCAL_CAL_OFFSET);
  EXPECT_EQ(w.type, MAGCAL_CAL_SOFT_IRON);
  Calibration c;
  c.offset = Eigen::Vector3d(b.values[0], b.values[1], b.values[2]);
  c.field_strength = b.values[3];
  c.soft_iron << w.values[0], w.values[1], w.values[2], w.values[1], w.values[3],
      w.values[4], w.values[2], w.values[4], w.values[5];
  return c;
}

Eigen::Matrix3Xd SamplesOf(const std::vector<Line>& lines) {
  const std::vector<Line> samples = SampleLines(lines);
  Eigen::Matrix3Xd raw(3, static_cast<Eigen::Index>(samples.size()));
  for (std::size_t i = 0; i < samples.size(); ++i) {
    magcal_sample s;
    Parse(samples[i].text, &s);
    raw.col(static_cast<Eigen::Index>(i)) << s.x, s.y, s.z;
  }
  return raw;
}

Simulation Motion(Trajectory trajectory, std::int64_t samples, std::uint64_t seed) {
  SimulationOptions options;
  options.truth = thesis_truth();
  options.trajectory = trajectory;
  options.samples = samples;
  options.quantisation = 0.0;  // the simulated AK8963 quantises
  options.seed = seed;
  return simulate(options);
}

TEST(StreamerCalibrationTest, RunFitsTheTurningDeviceSavesAndSurvivesAReset) {
  SimFlash flash;
  std::vector<Line> result;
  Calibration device;
  {
    CalHarness h(&flash);
    const std::vector<Line> start = h.Run(300);
    ASSERT_EQ(WithPrefix(start, "# calibration: none").size(), 1u);
    std::vector<Line> lines = h.Command('s');
    ASSERT_EQ(WithPrefix(lines, "# calibration run started").size(), 1u);
    // 20 s of tumbling at 100 Hz.
    const Simulation motion = Motion(Trajectory::kTumble, 2000, 5);
    const std::vector<Line> run = h.Turn(motion.raw);
    const std::vector<Line> progress = WithPrefix(run, "$CALP,");
    ASSERT_GE(progress.size(), 18u);
    std::uint32_t last = 0;
    for (const Line& line : progress) {
      const magcal_cal_line p = ParseCal(line.text);
      EXPECT_GE(p.samples, last);
      last = p.samples;
      EXPECT_EQ(p.cells, 100u);
    }
    EXPECT_GE(ParseCal(progress.back().text).cells_covered, 95u);

    result = h.Command('e');
    ASSERT_GE(result.size(), 5u);
    for (const Line& line : result)
      std::printf("%s", line.text.c_str());  // docs/protocol.md shows them
    EXPECT_TRUE(
        StartsWith(result[0].text, "# calibration accepted: predicted heading error "))
        << result[0].text;
    const magcal_cal_line r = ParseCal(result[1].text);
    EXPECT_EQ(r.type, MAGCAL_CAL_RESULT);
    EXPECT_EQ(r.origin, MAGCAL_CAL_FROM_RUN);
    EXPECT_EQ(r.status, MAGCAL_CAL_OK);
    device = FromLines(result[2].text, result[3].text);
    EXPECT_TRUE(StartsWith(result[4].text, "# calibration saved to flash (record 1: "))
        << result[4].text;

    // The host's fit of the same samples, read back from the lines the run streamed.
    const Eigen::Matrix3Xd logged = SamplesOf(run);
    EXPECT_NEAR(static_cast<double>(r.samples), static_cast<double>(logged.cols()), 3.0);
    const FitSummary host = fit(logged, FitOptions());
    ASSERT_TRUE(host.ok()) << host.message;
    // Both fit the same samples: they differ by much less than either errs (the accuracy
    // suites find the device within a few percent of the library's error; the lines
    // round b to 0.001 uT and W to 1e-6).
    const double difference = internal::direction_error_deg(host.calibration, device);
    EXPECT_LT(difference, 0.5 * host.predicted_direction_error_noise_deg) << difference;
    // And the device's is right: within 3 predicted sigmas of the truth.
    EXPECT_LT(internal::direction_error_deg(motion.truth, device),
              3.0 * r.heading_error_deg);
    std::printf(
        "device vs host fit of the same %lld samples: %.4f deg apart; predicted "
        "%.4f (device) %.4f (host) deg\n",
        static_cast<long long>(logged.cols()), difference, r.heading_error_deg,
        host.predicted_direction_error_noise_deg);
  }
  // A reset: the stored calibration applies, and 'g' reads it back as it was sent.
  CalHarness h(&flash);
  const std::vector<Line> start = h.Run(300);
  ASSERT_EQ(WithPrefix(start, "# calibration: stored in flash (record 1: ").size(), 1u);
  const std::vector<Line> got = h.Command('g');
  ASSERT_EQ(got.size(), 3u);
  const magcal_cal_line stored = ParseCal(got[0].text);
  EXPECT_EQ(stored.origin, MAGCAL_CAL_FROM_FLASH);
  EXPECT_EQ(stored.status, MAGCAL_CAL_OK);
  EXPECT_EQ(got[1].text, result[2].text);
  EXPECT_EQ(got[2].text, result[3].text);
  // 'c' applies it.
  const std::vector<Line> calibrated = h.Command('c');
  ASSERT_FALSE(calibrated.empty());
  EXPECT_EQ(calibrated.front().text, "# calibrated output on: h = W (m - b)\r\n");
  const std::vector<Line> samples = SampleLines(h.Run(100));
  ASSERT_FALSE(samples.empty());
  const std::array<double, 3> m = h.MeasuredField_uT();
  const FirmwareCalibration* applied = calrun_active(h.calrun.get());
  ASSERT_NE(applied, nullptr);
  std::array<double, 3> expected{};
  for (int row = 0; row < 3; ++row) {
    for (int col = 0; col < 3; ++col) {
      expected[row] +=
          double{applied->soft_iron[row][col]} * (m[col] - applied->offset[col]);
    }
  }
  ExpectSampleNear(samples.back().text, expected);
}

TEST(StreamerCalibrationTest, ARefusedRunSavesNothingAndSaysWhatToDo) {
  SimFlash flash;
  CalHarness h(&flash);
  h.Run(300);
  h.Command('s');
  h.Turn(Motion(Trajectory::kYawOnly, 1500, 6).raw);  // a flat sweep: coverage ~ 1/3
  const std::vector<Line> result = h.Command('e');
  ASSERT_EQ(result.size(), 2u);
  EXPECT_TRUE(StartsWith(result[0].text, "# calibration refused, ill-conditioned: "))
      << result[0].text;
  EXPECT_NE(result[0].text.find("rotate"), std::string::npos) << result[0].text;
  const magcal_cal_line r = ParseCal(result[1].text);
  EXPECT_EQ(r.status, MAGCAL_CAL_ILL_CONDITIONED);
  EXPECT_LT(r.cells_covered, 50u);
  EXPECT_EQ(flash.erases(), 0);
  const std::vector<Line> got = h.Command('g');
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(ParseCal(got[0].text).status, MAGCAL_CAL_NONE);
  // The LED flickers for the refusal, then the streaming blink returns.
  const std::uint32_t now = static_cast<std::uint32_t>(h.sim.now_ms());
  int on = 0;
  for (std::uint32_t t = now; t < now + 1000; ++t) on += streamer_led(&h.streamer, t);
  EXPECT_EQ(on, 500);
  on = 0;
  for (std::uint32_t t = now + 3000; t < now + 4000; ++t)
    on += streamer_led(&h.streamer, t);
  EXPECT_EQ(on, 50);
}

// A compiled-in header with an alignment (MAGCAL_CAL_ALIGNMENT): the output is
// R W (m - b), 'c' says so, and 'g' gives R as a message after $CALW.
TEST(StreamerCalibrationTest, ACompiledAlignmentIsAppliedAndReported) {
  FirmwareCalibration calibration = {
      {21.5f, -30.25f, 12.0f},
      {{1.1f, 0.05f, -0.02f}, {0.05f, 0.9f, 0.03f}, {-0.02f, 0.03f, 1.0f}},
      45.0f,
      1u,
      {{0.0f, 1.0f, 0.0f}, {1.0f, 0.0f, 0.0f}, {0.0f, 0.0f, -1.0f}}};
  SimFlash flash;
  CalHarness h(&flash, &calibration);
  h.Run(300);
  const std::vector<Line> on = h.Command('c');
  ASSERT_EQ(on.size(), 1u);
  EXPECT_EQ(on[0].text, "# calibrated output on: h = R W (m - b)\r\n");
  const std::vector<Line> lines = h.Run(500);
  const auto m = h.MeasuredField_uT();
  std::array<double, 3> scaled{}, expected{};
  for (int row = 0; row < 3; ++row) {
    for (int col = 0; col < 3; ++col) {
      scaled[row] += calibration.soft_iron[row][col] * (m[col] - calibration.offset[col]);
    }
  }
  expected = {scaled[1], scaled[0], -scaled[2]};
  const std::vector<Line> samples = SampleLines(lines);
  ASSERT_FALSE(samples.empty());
  for (const Line& line : samples) ExpectSampleNear(line.text, expected);
  const std::vector<Line> got = h.Command('g');
  ASSERT_EQ(got.size(), 4u);
  EXPECT_EQ(ParseCal(got[0].text).origin, MAGCAL_CAL_COMPILED_IN);
  EXPECT_EQ(got[3].text,
            "# alignment R: 0.000000,1.000000,0.000000,1.000000,0.000000,0.000000,"
            "0.000000,0.000000,-1.000000\r\n");
}

TEST(StreamerCalibrationTest, ClearFallsBackToTheCompiledCalibration) {
  SimFlash flash;
  {
    CalHarness h(&flash, &kCompiledCalibration);
    h.Run(300);
    h.Command('s');
    h.Turn(Motion(Trajectory::kTumble, 1500, 7).raw);
    ASSERT_EQ(WithPrefix(h.Command('e'), "# calibration saved").size(), 1u);
    std::vector<Line> lines = h.Command('z');
    ASSERT_EQ(lines.size(), 1u);
    EXPECT_EQ(lines[0].text,
              "# stored calibration cleared; now applies: the compiled-in one\r\n");
    lines = h.Command('g');
    ASSERT_EQ(lines.size(), 3u);
    EXPECT_EQ(ParseCal(lines[0].text).origin, MAGCAL_CAL_COMPILED_IN);
    const Calibration compiled = FromLines(lines[1].text, lines[2].text);
    EXPECT_NEAR(compiled.offset.x(), kCompiledCalibration.offset[0], 5e-4);
  }
  CalHarness h(&flash, &kCompiledCalibration);
  EXPECT_EQ(WithPrefix(h.Run(300), "# calibration: compiled in").size(), 1u);
}

TEST(StreamerCalibrationTest, APowerCutDuringTheSaveKeepsTheOldCalibration) {
  SimFlash flash;
  std::string first_offset;
  {
    CalHarness h(&flash);
    h.Run(300);
    h.Command('s');
    h.Turn(Motion(Trajectory::kTumble, 1500, 8).raw);
    const std::vector<Line> result = h.Command('e');
    ASSERT_GE(result.size(), 5u);
    first_offset = result[2].text;
    h.Command('s');
    h.Turn(Motion(Trajectory::kTumble, 1500, 9).raw);
    flash.cut_power_after(kSectorBytes + 40, 1);  // in the middle of the new record
    h.Command('e');
  }
  flash.restore_power();
  CalHarness h(&flash);
  EXPECT_EQ(WithPrefix(h.Run(300), "# calibration: stored in flash (record 1: ").size(),
            1u);
  const std::vector<Line> got = h.Command('g');
  ASSERT_EQ(got.size(), 3u);
  EXPECT_EQ(got[1].text, first_offset);
}

TEST(StreamerCalibrationTest, CommandsOutsideTheirMomentSayWhy) {
  SimFlash flash;
  CalHarness h(&flash);
  h.sim.imu_present = false;
  h.Run(10);
  std::vector<Line> lines = h.Command('s');
  ASSERT_FALSE(lines.empty());
  EXPECT_EQ(lines.back().text, "# calibration run needs the sensor, which is down\r\n");
  h.sim.imu_present = true;
  h.Run(1500);
  ASSERT_TRUE(h.streamer.running);
  lines = h.Command('e');
  ASSERT_EQ(lines.size(), 1u);
  EXPECT_EQ(lines[0].text, "# no calibration run: 's' starts one\r\n");
  h.Command('s');
  lines = h.Command('s');
  ASSERT_EQ(lines.size(), 1u);
  EXPECT_TRUE(StartsWith(lines[0].text, "# calibration run already running"))
      << lines[0].text;
  // While running: raw output even with 'c' on, the LED at 4 Hz, '?' shows the run.
  h.Command('c');
  EXPECT_EQ(h.Command('c').front().text, "# no calibration: 's' starts a run\r\n");
  const std::uint32_t now = static_cast<std::uint32_t>(h.sim.now_ms());
  int on = 0;
  for (std::uint32_t t = now; t < now + 1000; ++t) on += streamer_led(&h.streamer, t);
  EXPECT_EQ(on, 500);
  lines = h.Command('?');
  ASSERT_EQ(lines.size(), 3u);
  EXPECT_TRUE(StartsWith(lines[2].text, "# calibration run: ")) << lines[2].text;
  lines = h.Command('q');
  ASSERT_EQ(lines.size(), 1u);
  EXPECT_NE(lines[0].text.find("s/e calibration run, z clear, g get"), std::string::npos);
}

}  // namespace
}  // namespace magcal::firmware_test
