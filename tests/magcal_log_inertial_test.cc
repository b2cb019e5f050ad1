// magcal_log and protocol 3's accelerometer and gyroscope ($IMU lines): the pairing with
// samples, the CSV columns, the live status's tilt and motion (in process), and end to
// end against magcal_sim --pty --inertial, read back by magcal_fit's reader.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "inertial.h"
#include "logger.h"
#include "magcal/read.h"
#include "status_words.h"
#include "support/pty_harness.h"

namespace magcal {
namespace {

using logger::CsvWriter;
using logger::InertialPairing;
using logger::Motion;
using logger::MotionTracker;
using testing::Child;
using testing::ScratchDir;

magcal_sample Sample(std::uint32_t seq, bool framed = true) {
  magcal_sample sample{};
  sample.x = 1.5f;
  sample.y = -2.25f;
  sample.z = 40.0f;
  sample.seq = seq;
  sample.has_seq = framed ? 1 : 0;
  return sample;
}

magcal_inertial Inertial(std::uint32_t seq, std::array<float, 3> accel = {0, 0, 9.80665f},
                         std::array<float, 3> gyro = {0, 0, 0}) {
  magcal_inertial inertial{};
  inertial.seq = seq;
  for (int i = 0; i < 3; ++i) {
    inertial.accel[i] = accel[i];
    inertial.gyro[i] = gyro[i];
  }
  return inertial;
}

std::vector<std::string> Lines(const std::string& path) {
  std::ifstream in(path);
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

// ---- Pieces ---------------------------------------------------------------------------

TEST(InertialPairing, ASampleClaimsTheImuLineOfItsSeqOnly) {
  InertialPairing pairing;
  EXPECT_FALSE(pairing.claim(Sample(0)).has_value());  // nothing held
  pairing.on_inertial(Inertial(1));
  const auto claimed = pairing.claim(Sample(1));
  ASSERT_TRUE(claimed.has_value());
  EXPECT_EQ(claimed->seq, 1u);
  EXPECT_EQ(pairing.unclaimed(), 0);
  // Its $MAG lost: the next sample has another seq and does not take it.
  pairing.on_inertial(Inertial(2));
  EXPECT_FALSE(pairing.claim(Sample(3)).has_value());
  EXPECT_EQ(pairing.unclaimed(), 1);
  // Two $IMU lines in a row: the first is nobody's.
  pairing.on_inertial(Inertial(4));
  pairing.on_inertial(Inertial(5));
  EXPECT_TRUE(pairing.claim(Sample(5)).has_value());
  EXPECT_EQ(pairing.unclaimed(), 2);
  // A plain sample has no seq to match.
  pairing.on_inertial(Inertial(6));
  EXPECT_FALSE(pairing.claim(Sample(6, /*framed=*/false)).has_value());
  EXPECT_EQ(pairing.unclaimed(), 3);
}

TEST(MotionTracker, TiltFromLevelEitherWayUpAndStaticOrMoving) {
  const float g = static_cast<float>(logger::kStandardGravity);
  const float pi = 3.14159265f;
  for (const double tilt : {0.0, 12.0, 30.0, 60.0, 89.0}) {
    for (const float up : {1.0f, -1.0f}) {  // face up, or (the AK8963's axes) -Z up
      MotionTracker tracker;
      const float t = static_cast<float>(tilt) * pi / 180.0f;
      for (int i = 0; i < 30; ++i) {
        const magcal_inertial s = Inertial(i, {0.0f, g * std::sin(t), up * g * std::cos(t)});
        tracker.add(&s);
      }
      const Motion motion = tracker.motion();
      ASSERT_TRUE(motion.known);
      EXPECT_NEAR(motion.tilt_deg, tilt, 1e-3);
      EXPECT_TRUE(motion.is_static);
    }
  }
  // Turning at 0.5 rad/s, or shaken (|a| 1.2 g), in any one sample of the window: moving.
  MotionTracker turning, shaken;
  for (int i = 0; i < 30; ++i) {
    const magcal_inertial turn = Inertial(i, {0, 0, g}, {0, 0, i == 20 ? 0.5f : 0.01f});
    const magcal_inertial shake = Inertial(i, {0, 0, i == 20 ? 1.2f * g : g});
    turning.add(&turn);
    shaken.add(&shake);
  }
  EXPECT_FALSE(turning.motion().is_static);
  EXPECT_FALSE(shaken.motion().is_static);
  // The gyroscope's zero-rate offset (5 deg/s) and a 3 % scale error still read static.
  MotionTracker offset;
  for (int i = 0; i < 30; ++i) {
    const magcal_inertial s = Inertial(i, {0, 0, 1.03f * g}, {0.0873f, 0, 0});
    offset.add(&s);
  }
  EXPECT_TRUE(offset.motion().is_static);
  EXPECT_EQ(logger::motion_word(offset.motion()), "tilt 0 deg static");
  EXPECT_EQ(logger::motion_word(turning.motion()), "tilt 0 deg moving");
  // Samples without them for a window's length: nothing known any more.
  for (std::size_t i = 0; i < MotionTracker::kWindow; ++i) offset.add(nullptr);
  EXPECT_FALSE(offset.motion().known);
  EXPECT_EQ(logger::motion_word(offset.motion()), "");
  EXPECT_EQ(logger::motion_word(MotionTracker().motion()), "");
}

TEST(StatusWords, ShowTheMotionAtTheEndOfTheLine) {
  logger::LiveFigures figures;
  figures.counts.samples = 10;
  logger::StatusWords words = logger::status_words(figures);
  EXPECT_EQ(words.motion, "");
  EXPECT_EQ(words.line().find("tilt"), std::string::npos);
  figures.counts.motion.known = true;
  figures.counts.motion.tilt_deg = 17.4;
  figures.counts.motion.is_static = false;
  words = logger::status_words(figures);
  EXPECT_EQ(words.motion, "tilt 17 deg moving");
  EXPECT_NE(words.line().find("  tilt 17 deg moving"), std::string::npos) << words.line();
}

TEST(CsvWriter, ImuColumnsWhenAnEarlySampleHasThemEmptyCellsWhereLost) {
  ScratchDir dir;
  CsvWriter csv;
  std::string error;
  ASSERT_TRUE(csv.open(dir / "a.csv", false, &error)) << error;
  csv.set_units("uT");
  // The first sample's $IMU line was cut (the port opened mid-line): held, not decided.
  csv.write_sample(0.01, Sample(7));
  csv.write_comment("device: # hello");
  const magcal_inertial inertial = Inertial(8, {0.125f, -0.5f, 9.75f}, {0.0125f, 0, -1.5f});
  csv.write_sample(0.02, Sample(8), &inertial);
  csv.write_sample(0.03, Sample(9));  // its $IMU lost on the wire
  EXPECT_TRUE(csv.has_inertial_columns());
  ASSERT_TRUE(csv.close(&error)) << error;
  const std::vector<std::string> lines = Lines(dir / "a.csv");
  const std::vector<std::string> expected = {
      "t_s,mag_x_uT,mag_y_uT,mag_z_uT,seq,acc_x_mps2,acc_y_mps2,acc_z_mps2,gyr_x_radps,"
      "gyr_y_radps,gyr_z_radps",
      "0.010000,1.5,-2.25,40,7,,,,,,",
      "# device: # hello",
      "0.020000,1.5,-2.25,40,8,0.125,-0.5,9.75,0.0125,0,-1.5",
      "0.030000,1.5,-2.25,40,9,,,,,,",
  };
  EXPECT_EQ(lines, expected);

  // magcal_fit's reader takes them as the samples' accelerometer and gyroscope.
  Samples samples;
  const ReadReport report = read_samples(dir / "a.csv", ReadOptions(), &samples);
  ASSERT_TRUE(report.ok()) << report.message;
  ASSERT_EQ(samples.size(), 3);
  ASSERT_EQ(samples.accel.cols(), 3);
  ASSERT_EQ(samples.gyro.cols(), 3);
  EXPECT_TRUE(std::isnan(samples.accel(0, 0)));
  EXPECT_DOUBLE_EQ(samples.accel(2, 1), 9.75);
  EXPECT_DOUBLE_EQ(samples.gyro(2, 1), -1.5);
  EXPECT_TRUE(std::isnan(samples.gyro(0, 2)));
}

TEST(CsvWriter, NoImuColumnsAfterTheFirstSamplesCameWithout) {
  ScratchDir dir;
  CsvWriter csv;
  std::string error;
  ASSERT_TRUE(csv.open(dir / "b.csv", false, &error)) << error;
  for (std::uint32_t i = 0; i < CsvWriter::kHeaderSamples; ++i) {
    csv.write_sample(0.01 * i, Sample(i));
  }
  EXPECT_FALSE(csv.has_inertial_columns());
  const magcal_inertial late = Inertial(9);
  csv.write_sample(0.1, Sample(9), &late);  // too late for the header: not written
  ASSERT_TRUE(csv.close(&error)) << error;
  const std::vector<std::string> lines = Lines(dir / "b.csv");
  ASSERT_EQ(lines.size(), CsvWriter::kHeaderSamples + 2);
  EXPECT_EQ(lines[0], "t_s,mag_x,mag_y,mag_z,seq");
  EXPECT_EQ(lines.back(), "0.100000,1.5,-2.25,40,9");

  // A slow plain stream: its header is written after kHeaderWait_s, not held longer.
  CsvWriter slow;
  ASSERT_TRUE(slow.open(dir / "c.csv", false, &error)) << error;
  slow.write_sample(5.0, Sample(0, /*framed=*/false));
  slow.flush_if_due(5.0 + CsvWriter::kHeaderWait_s / 2, 0.0);
  EXPECT_EQ(Lines(dir / "c.csv").size(), 0u);
  slow.flush_if_due(5.0 + CsvWriter::kHeaderWait_s, 0.0);
  EXPECT_EQ(Lines(dir / "c.csv"), (std::vector<std::string>{"t_s,mag_x,mag_y,mag_z",
                                                            "5.000000,1.5,-2.25,40"}));
  ASSERT_TRUE(slow.close(&error)) << error;
}

// ---- End to end -----------------------------------------------------------------------

// The device's record: seq,x,y,z,ax,ay,az,gx,gy,gz as sent.
std::vector<std::vector<std::string>> Record(const std::string& path) {
  std::vector<std::vector<std::string>> rows;
  const std::vector<std::string> lines = Lines(path);
  for (std::size_t i = 1; i < lines.size(); ++i) rows.push_back(testing::split(lines[i]));
  return rows;
}

TEST(MagcalLogInertial, RecordsTheDevicesAccelerometerAndGyroscopeAsColumns) {
  ScratchDir dir;
  Child device({MAGCAL_SIM_BIN, "--pty", "--inertial", "--trajectory", "smooth-tumble",
                "--rate", "500", "--samples", "1500", "--record", dir / "sent.csv",
                "--fault", "checksum@300", "--fault", "drop@400"},
               dir / "sim.out", dir / "sim.err", /*stdout_pipe=*/true);
  const std::string pty = device.read_line();
  ASSERT_EQ(pty.rfind("/dev/", 0), 0u) << device.stderr_text();
  Child logger({MAGCAL_LOG_BIN, "-p", pty, "-o", dir / "out.csv", "--units", "uT",
                "--status", "tty", "--summary-json", dir / "log.json"},
               dir / "log.out", dir / "log.err");
  EXPECT_EQ(logger.wait(), 4) << logger.stderr_text();  // the device hangs up at the end
  EXPECT_EQ(device.wait(), 0) << device.stderr_text();

  const auto sent = Record(dir / "sent.csv");
  ASSERT_EQ(sent.size(), 1498u);  // the checksum and the drop consumed two
  ASSERT_EQ(Lines(dir / "sent.csv").front(), "seq,x,y,z,ax,ay,az,gx,gy,gz");
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  for (const std::string& line : Lines(dir / "out.csv")) {
    if (line.empty() || line[0] == '#') continue;
    if (header.empty()) {
      header = testing::split(line);
    } else {
      rows.push_back(testing::split(line));
    }
  }
  const std::vector<std::string> expected_header = {
      "t_s",        "mag_x_uT",   "mag_y_uT",   "mag_z_uT",    "seq",        "acc_x_mps2",
      "acc_y_mps2", "acc_z_mps2", "gyr_x_radps", "gyr_y_radps", "gyr_z_radps"};
  ASSERT_EQ(header, expected_header);
  ASSERT_EQ(rows.size(), sent.size());
  for (std::size_t i = 0; i < rows.size(); ++i) {
    ASSERT_EQ(rows[i].size(), 11u);
    ASSERT_EQ(sent[i].size(), 10u);
    EXPECT_EQ(rows[i][4], sent[i][0]);
    // Every value, magnetometer, accelerometer and gyroscope, as the same float as sent.
    for (int v = 1; v < 10; ++v) {
      EXPECT_EQ(std::strtof(rows[i][v < 4 ? v : v + 1].c_str(), nullptr),
                std::strtof(sent[i][v].c_str(), nullptr))
          << "row " << i << " value " << v;
    }
  }
  const nlohmann::json summary =
      nlohmann::json::parse(testing::read_file(dir / "log.json"), nullptr, false);
  ASSERT_FALSE(summary.is_discarded());
  EXPECT_EQ(summary["inertial_samples"], 1498);
  // The $IMU lines before the corrupted and the dropped $MAG were not sent (the fault
  // takes the whole sample), so none is left over.
  EXPECT_EQ(summary["inertial_unclaimed"], 0);
  EXPECT_EQ(summary["bad_total"], 1);
  const std::string err = logger.stderr_text();
  EXPECT_NE(err.find("accelerometer and gyroscope: 1498 of 1498 samples"), std::string::npos)
      << err;
  // The status line says the tilt and that a tumbling hand is moving.
  EXPECT_NE(err.find(" deg moving"), std::string::npos) << err;

  // magcal_fit's reader takes the columns as Samples::accel and ::gyro, with no flags.
  Samples samples;
  const ReadReport report = read_samples(dir / "out.csv", ReadOptions(), &samples);
  ASSERT_TRUE(report.ok()) << report.message;
  ASSERT_EQ(samples.size(), 1498);
  ASSERT_EQ(samples.accel.cols(), 1498);
  ASSERT_EQ(samples.gyro.cols(), 1498);
  for (Eigen::Index i = 0; i < samples.size(); ++i) {
    for (int axis = 0; axis < 3; ++axis) {
      const std::size_t k = static_cast<std::size_t>(i);
      EXPECT_FLOAT_EQ(static_cast<float>(samples.accel(axis, i)),
                      std::strtof(sent[k][4 + axis].c_str(), nullptr));
      EXPECT_FLOAT_EQ(static_cast<float>(samples.gyro(axis, i)),
                      std::strtof(sent[k][7 + axis].c_str(), nullptr));
    }
  }
}

TEST(MagcalLogInertial, AVehicleOnTheGroundShowsItsSmallTilt) {
  ScratchDir dir;
  Child device({MAGCAL_SIM_BIN, "--pty", "--inertial", "--trajectory", "level-vehicle",
                "--max-tilt", "5", "--rate", "200", "--samples", "800"},
               dir / "sim.out", dir / "sim.err", /*stdout_pipe=*/true);
  const std::string pty = device.read_line();
  ASSERT_EQ(pty.rfind("/dev/", 0), 0u) << device.stderr_text();
  Child logger({MAGCAL_LOG_BIN, "-p", pty, "-o", dir / "out.csv", "--status", "tty"},
               dir / "log.out", dir / "log.err");
  EXPECT_EQ(logger.wait(), 4) << logger.stderr_text();
  EXPECT_EQ(device.wait(), 0) << device.stderr_text();
  const std::string err = logger.stderr_text();
  const std::size_t at = err.rfind("  tilt ");
  ASSERT_NE(at, std::string::npos) << err;
  // Pitch and roll within 5 deg each, plus the turns' and speed changes' accelerations.
  EXPECT_LE(std::atof(err.c_str() + at + 7), 12.0) << err.substr(at);
}

}  // namespace
}  // namespace magcal
