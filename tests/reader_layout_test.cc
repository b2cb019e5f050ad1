// Which sensor each column is (reader_layout.cc): accelerometer and gyroscope columns
// beside the magnetometer, logs with two magnetometers or none, units rows, and what a
// header-less file's data says.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <sstream>
#include <string>

#include "magcal/read.h"
#include "read_internal.h"

namespace magcal {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;
using Status = ReadReport::Status;

ReadReport Read(const std::string& text, Samples* samples,
                const ReadOptions& options = ReadOptions()) {
  std::istringstream input(text);
  return read_samples(input, options, samples);
}

bool IsNaN(const Eigen::Vector3d& v) { return v.array().isNaN().all(); }

// ---------------------------------------------------------------- accel and gyro

TEST(ReaderLayoutTest, AccelerometerAndGyroscopeBesideTheMagnetometer) {
  Samples s;
  const ReadReport r = Read(
      "t_ms,Accel X (g),Accel Y (g),Accel Z (g),gx,gy,gz,mag_x_uT,mag_y_uT,mag_z_uT\n"
      "0,0.1,0.2,1.0,1,2,3,10,20,30\n"
      "10,0.2,0.3,0.9,4,5,6,11,21,31\n",
      &s);
  ASSERT_TRUE(r.ok()) << r.message;
  ASSERT_EQ(s.size(), 2);
  EXPECT_EQ(s.accel.col(1), Eigen::Vector3d(0.2, 0.3, 0.9));
  EXPECT_EQ(s.gyro.col(0), Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(s.accel_units, "g");
  EXPECT_EQ(s.gyro_units, "");
  EXPECT_EQ(s.accel_column_names[0], "Accel X (g)");
  EXPECT_EQ(s.gyro_column_names[2], "gz");
  EXPECT_EQ(s.units, "uT");
  ASSERT_NE(r.used_columns(Sensor::kAccelerometer), nullptr);
  EXPECT_EQ(r.used_columns(Sensor::kAccelerometer)->columns,
            (std::array<std::int64_t, 3>{2, 3, 4}));
  EXPECT_EQ(r.DescribeColumns(),
            "accelerometer Accel X (g),Accel Y (g),Accel Z (g) (2,3,4) g; gyroscope "
            "gx,gy,gz (5,6,7); magnetometer mag_x_uT,mag_y_uT,mag_z_uT (8,9,10) uT");
}

TEST(ReaderLayoutTest, AMissingInertialValueIsNaNNotADroppedSample) {
  Samples s;
  const ReadReport r = Read(
      "mx,my,mz,ax,ay,az,gx,gy,gz\n"
      "1,2,3,4,5,6,7,8,9\n"
      "1,2,3,,5,6,7,8,x\n"  // empty and text
      "1,2,3,nan,5,6\n"     // short line: the gyroscope is missing
      "1,2,3\n",            // only the magnetometer
      &s);
  ASSERT_TRUE(r.ok()) << r.message;
  ASSERT_EQ(s.size(), 4);
  EXPECT_EQ(r.lines_skipped, 0);
  EXPECT_TRUE(std::isnan(s.accel(0, 1)));
  EXPECT_EQ(s.accel(1, 1), 5.0);
  EXPECT_TRUE(std::isnan(s.gyro(2, 1)));
  EXPECT_TRUE(std::isnan(s.accel(0, 2)));
  EXPECT_TRUE(IsNaN(s.gyro.col(2)));
  EXPECT_TRUE(IsNaN(s.accel.col(3)));
  EXPECT_TRUE(s.raw.allFinite());
}

TEST(ReaderLayoutTest, InertialColumnsChosenByNameOrIndex) {
  const std::string text = "t,p1,p2,p3,q1,q2,q3,mx,my,mz\n0,1,2,3,4,5,6,7,8,9\n";
  Samples s;
  ReadOptions o;
  o.accel_columns = {"P1", "p2", "p3"};
  o.gyro_columns = {"5", "6", "7"};
  ReadReport r = Read(text, &s, o);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_EQ(s.accel.col(0), Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(s.gyro.col(0), Eigen::Vector3d(4, 5, 6));
  EXPECT_EQ(s.gyro_column_names[0], "q1");
  // Not found, or beyond the header: refused, naming the option.
  o.accel_columns = {"ax", "ay", "az"};
  r = Read(text, &s, o);
  EXPECT_EQ(r.status, Status::kBadColumns);
  EXPECT_EQ(r.message,
            "accel_columns ax,ay,az not found in the header (header on line 1: "
            "'t,p1,p2,p3,q1,q2,q3,...')");
  o.accel_columns = {"11", "12", "13"};
  r = Read(text, &s, o);
  EXPECT_EQ(r.status, Status::kBadColumns);
  EXPECT_THAT(r.message, HasSubstr("accel_columns: a column beyond the header's 10"));
  // Header-less 9-column IMU dump: every sensor by index.
  o = ReadOptions();
  o.columns = {"7", "8", "9"};
  o.accel_columns = {"1", "2", "3"};
  o.gyro_columns = {"4", "5", "6"};
  r = Read("1,2,3,4,5,6,7,8,9\n", &s, o);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_EQ(s.raw.col(0), Eigen::Vector3d(7, 8, 9));
  EXPECT_EQ(s.accel.col(0), Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(s.gyro_column_names[0], "column 4");
  // Names without a header cannot be found.
  o.accel_columns = {"ax", "ay", "az"};
  r = Read("1,2,3,4,5,6,7,8,9\n", &s, o);
  EXPECT_EQ(r.status, Status::kBadColumns);
  EXPECT_THAT(r.message, HasSubstr("accel_columns ax,ay,az not found: no header line"));
}

TEST(ReaderLayoutTest, OptionsRefuseSharedOrMalformedColumns) {
  ReadOptions o;
  std::string why;
  o.columns = {"1", "2", "3"};
  o.accel_columns = {"3", "4", "5"};
  EXPECT_FALSE(o.Validate(&why));
  EXPECT_EQ(why, "columns and accel_columns share column 3");
  o.accel_columns = {"ax", "AY", "az"};
  o.gyro_columns = {"gx", "ay", "gz"};
  EXPECT_FALSE(o.Validate(&why));
  EXPECT_EQ(why, "accel_columns and gyro_columns share column ay");
  o.gyro_columns = {"1", "g"};
  EXPECT_FALSE(o.Validate(&why));
  EXPECT_EQ(why, "gyro_columns: expected 3 names or 3 1-based indices, got 2");
  o = ReadOptions();
  o.accel_max_gap_periods = 1.0;
  EXPECT_FALSE(o.Validate(&why));
  EXPECT_THAT(why, HasSubstr("accel_max_gap_periods"));
  // Names and indices of two options can only meet in a header.
  o = ReadOptions();
  o.columns = {"mx", "my", "mz"};
  o.accel_columns = {"1", "2", "3"};
  Samples s;
  const ReadReport r = Read("mx,my,mz\n1,2,3\n", &s, o);
  EXPECT_EQ(r.status, Status::kBadColumns);
  EXPECT_EQ(r.message,
            "column 1 ('mx') is both the magnetometer's and the accelerometer's");
}

TEST(ReaderLayoutTest, SubsamplingKeepsTheInertialColumnsWithTheirSamples) {
  // Each line's accelerometer is twice its magnetometer and its gyroscope minus it, so
  // any misalignment after subsampling shows.
  std::string text = "mx,my,mz,ax,ay,az,gx,gy,gz\n";
  const int n = 3000;
  const double golden = M_PI * (3.0 - std::sqrt(5.0));
  for (int i = 0; i < n; ++i) {
    const double z = 1.0 - 2.0 * (i + 0.5) / n;
    const double r = std::sqrt(1.0 - z * z);
    const Eigen::Vector3d m(40 * r * std::cos(golden * i), 40 * r * std::sin(golden * i),
                            40 * z);
    char line[200];
    std::snprintf(line, sizeof line, "%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f\n",
                  m.x(), m.y(), m.z(), 2 * m.x(), 2 * m.y(), 2 * m.z(), -m.x(), -m.y(),
                  -m.z());
    text += line;
  }
  ReadOptions o;
  o.max_samples = 150;
  Samples s;
  const ReadReport r = Read(text, &s, o);
  ASSERT_TRUE(r.ok()) << r.message;
  ASSERT_TRUE(r.subsampled);
  ASSERT_EQ(s.size(), 150);
  ASSERT_EQ(s.accel.cols(), 150);
  ASSERT_EQ(s.gyro.cols(), 150);
  // The values were printed with 6 decimals: 2 * m and -m are exact to 1e-6.
  EXPECT_LT((s.accel - 2.0 * s.raw).cwiseAbs().maxCoeff(), 2e-6);
  EXPECT_LT((s.gyro + s.raw).cwiseAbs().maxCoeff(), 2e-6);
}

// ---------------------------------------------------------------- never the magnetometer

TEST(ReaderLayoutTest, AnAccelerometerIsNeverTakenForTheMagnetometer) {
  Samples s;
  // Three or four columns under an accelerometer's names were read as the magnetometer.
  ReadReport r = Read("ax,ay,az\n0.1,0.2,1.0\n", &s);
  EXPECT_EQ(r.status, Status::kBadColumns);
  EXPECT_EQ(r.message,
            "no magnetometer columns: found accelerometer ax,ay,az (1,2,3) in the header "
            "on line 1 ('ax,ay,az'); choose the magnetometer's columns with --columns");
  r = Read("t,acc_x,acc_y,acc_z\n0,0.1,0.2,1.0\n", &s);
  EXPECT_EQ(r.status, Status::kBadColumns);
  EXPECT_THAT(r.message, HasSubstr("found accelerometer acc_x,acc_y,acc_z (2,3,4)"));
  EXPECT_THAT(r.message, HasSubstr("--accel FILE"));
  // One axis is enough to refuse.
  r = Read("gyro_x,b,c\n1,2,3\n", &s);
  EXPECT_EQ(r.status, Status::kBadColumns);
  EXPECT_THAT(r.message, HasSubstr("found gyroscope gyro_x (1)"));
  // Not even when the user points at it: by name or by index.
  ReadOptions o;
  o.columns = {"acc_x", "acc_y", "acc_z"};
  r = Read("acc_x,acc_y,acc_z,mx,my,mz\n1,2,3,4,5,6\n", &s, o);
  EXPECT_EQ(r.status, Status::kBadColumns);
  EXPECT_EQ(r.message,
            "columns: column 1 ('acc_x') names an accelerometer axis, not a "
            "magnetometer's: choose it with --accel-columns");
  o.columns = {"2", "3", "4"};
  r = Read("t,ax,ay,az\n0,1,2,3\n", &s, o);
  EXPECT_EQ(r.status, Status::kBadColumns);
  EXPECT_THAT(r.message, HasSubstr("column 2 ('ax') names an accelerometer axis"));
  EXPECT_EQ(s.size(), 0);
}

TEST(ReaderLayoutTest, SuggestionsSkipColumnsNamedAsOtherQuantities) {
  Samples s;
  // The last three columns a name does not claim, not the last three.
  ReadReport r = Read(
      "t,acc_x,acc_y,acc_z,bx,by,bz,gyr_x,gyr_y,gyr_z,temp\n"
      "0,1,2,3,4,5,6,7,8,9,20\n",
      &s);
  EXPECT_EQ(r.status, Status::kBadColumns);
  EXPECT_THAT(r.message, HasSubstr("choose them with --columns (e.g. --columns 5,6,7)"));
  EXPECT_THAT(r.message, HasSubstr("found accelerometer acc_x,acc_y,acc_z (2,3,4) and "
                                   "gyroscope gyr_x,gyr_y,gyr_z (8,9,10)"));
  // None left: no columns to suggest.
  r = Read("acc_x,acc_y,acc_z,gyr_x,gyr_y,gyr_z,temp\n1,2,3,4,5,6,7\n", &s);
  EXPECT_EQ(r.status, Status::kBadColumns);
  EXPECT_THAT(r.message, Not(HasSubstr("e.g.")));
  EXPECT_THAT(r.message, HasSubstr("choose the magnetometer's columns with --columns"));
  // Named x, y, z in another order: suggested in axis order.
  r = Read("time,seconds_elapsed,z,y,x\n1,0.1,3,2,1\n", &s);
  EXPECT_EQ(r.status, Status::kBadColumns);
  EXPECT_THAT(r.message, HasSubstr("(e.g. --columns 5,4,3)"));
  // A header naming no sensor at all: quaternions and flags are left out too.
  r = Read("a,b,c,d,opt_qw,opt_qx,opt_qy,opt_qz,movement\n1,2,3,4,5,6,7,8,9\n", &s);
  EXPECT_EQ(r.status, Status::kBadColumns);
  EXPECT_THAT(r.message, HasSubstr("(e.g. --columns 2,3,4)"));
}

// ---------------------------------------------------------------- two magnetometers

TEST(ReaderLayoutTest, ALogWithTwoMagnetometersSaysWhichIsRead) {
  const std::string text =
      "time,mag1_x,mag1_y,mag1_z,mag2_x_uT,mag2_y_uT,mag2_z_uT\n0,1,2,3,4,5,6\n";
  Samples s;
  ReadReport r = Read(text, &s);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_EQ(s.raw.col(0), Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(
      r.message,
      "the header names another magnetometer, mag2_x_uT,mag2_y_uT,mag2_z_uT (5,6,7), "
      "not read: choose it with --columns 5,6,7");
  ASSERT_EQ(r.sensor_columns.size(), 2u);
  EXPECT_TRUE(r.sensor_columns[0].used);
  EXPECT_FALSE(r.sensor_columns[1].used);
  EXPECT_EQ(r.sensor_columns[1].units, "uT");
  EXPECT_EQ(r.DescribeColumns(),
            "magnetometer mag1_x,mag1_y,mag1_z (2,3,4); not used: magnetometer "
            "mag2_x_uT,mag2_y_uT,mag2_z_uT (5,6,7) uT");
  // Chosen: the other one is read, and still listed, without a warning.
  ReadOptions o;
  o.columns = {"5", "6", "7"};
  r = Read(text, &s, o);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_EQ(s.raw.col(0), Eigen::Vector3d(4, 5, 6));
  EXPECT_TRUE(r.message.empty()) << r.message;
  ASSERT_EQ(r.sensor_columns.size(), 2u);
  EXPECT_FALSE(r.sensor_columns[0].used);
  EXPECT_TRUE(r.sensor_columns[1].used);
  // A refusal keeps the columns: every value NaN.
  r = Read("mag1_x,mag1_y,mag1_z,mag2_x,mag2_y,mag2_z\nnan,nan,nan,1,2,3\n", &s);
  EXPECT_EQ(r.status, Status::kNoSamples);
  EXPECT_EQ(r.sensor_columns.size(), 2u);
}

// ---------------------------------------------------------------- units rows

TEST(ReaderLayoutTest, SemicolonLogWithAUnitsRow) {
  Samples s;
  const ReadReport r = Read(
      "time;mag_x;mag_y;mag_z;acc_x;acc_y;acc_z\n"
      "ms;\xc2\xb5T;\xc2\xb5T;\xc2\xb5T;m/s^2;m/s^2;m/s^2\n"
      "10;1,5;-2,25;3;0;0;9,81\n"
      "20;1,0;2,0;3,0;0;0;9,8\n",
      &s);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_EQ(r.lines_skipped, 0);
  EXPECT_TRUE(r.message.empty()) << r.message;
  ASSERT_EQ(s.size(), 2);
  EXPECT_EQ(s.raw.col(0), Eigen::Vector3d(1.5, -2.25, 3));
  EXPECT_EQ(s.units, "uT");
  EXPECT_EQ(s.accel_units, "m/s^2");
  EXPECT_DOUBLE_EQ(s.time_s[1], 0.02);  // the row's "ms"
  EXPECT_EQ(s.line_numbers[0], 3);
  EXPECT_THAT(r.layout, HasSubstr("semicolon separated; header on line 1; units row on "
                                  "line 2; columns mag_x,mag_y,mag_z (2,3,4)"));
  EXPECT_THAT(r.layout, HasSubstr("units uT"));
  ASSERT_NE(r.used_columns(Sensor::kMagnetometer), nullptr);
  EXPECT_EQ(r.used_columns(Sensor::kMagnetometer)->units, "uT");
}

TEST(ReaderLayoutTest, UnitsInTheNamesOutrankTheUnitsRow) {
  Samples s;
  const ReadReport r =
      Read("t_s,mag_x_gauss,mag_y_gauss,mag_z_gauss\n[ms],[uT],[uT],[uT]\n1,2,3,4\n", &s);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_EQ(s.units, "gauss");
  EXPECT_DOUBLE_EQ(s.time_s[0], 1.0);
  // A text line after the header that is not units is still a malformed line.
  const ReadReport bad = Read("mx,my,mz\nfoo,bar,baz\n1,2,3\n", &s);
  ASSERT_TRUE(bad.ok());
  EXPECT_EQ(bad.lines_skipped, 1);
}

// ---------------------------------------------------------------- no names

// N directions over the sphere (Fibonacci lattice) times `scale`, plus noise (fixed
// seed), as "x,y,z" lines; with `counter`, a leading sample counter.
std::string Sphere(double scale, int n, bool counter = false) {
  std::mt19937 rng(11);
  std::normal_distribution<double> noise(0.0, 0.02 * scale);
  const double golden = M_PI * (3.0 - std::sqrt(5.0));
  std::string text;
  for (int i = 0; i < n; ++i) {
    const double z = 1.0 - 2.0 * (i + 0.5) / n;
    const double r = std::sqrt(1.0 - z * z);
    char line[128];
    std::snprintf(line, sizeof line, "%s%.6f,%.6f,%.6f\n",
                  counter ? (std::to_string(i) + ",").c_str() : "",
                  scale * r * std::cos(golden * i) + noise(rng),
                  scale * r * std::sin(golden * i) + noise(rng), scale * z + noise(rng));
    text += line;
  }
  return text;
}

TEST(ReaderLayoutTest, AHeaderlessAccelerometerIsRefused) {
  Samples s;
  // A hand-turned accelerometer in m/s^2 looks like a perfect sphere: it was
  // "calibrated" with exit 0.
  ReadReport r = Read(Sphere(9.80665, 300), &s);
  EXPECT_EQ(r.status, Status::kBadColumns);
  EXPECT_THAT(r.message, HasSubstr("no header names the magnetometer, and columns 1,2,3 "
                                   "read as an accelerometer: their magnitude about the "
                                   "origin is 9."));
  EXPECT_THAT(r.message, HasSubstr("1 g in m/s^2"));
  EXPECT_THAT(r.message, HasSubstr("say so with --columns 1,2,3"));
  EXPECT_EQ(s.size(), 0);
  // The same with a counter, in g; also under a header that names nothing.
  r = Read(Sphere(1.0, 300, true), &s);
  EXPECT_EQ(r.status, Status::kBadColumns);
  EXPECT_THAT(r.message, HasSubstr("columns 2,3,4 read as an accelerometer"));
  r = Read("x,y,z\n" + Sphere(1.0, 300), &s);
  EXPECT_EQ(r.status, Status::kBadColumns);
  // Told, the reader takes them.
  ReadOptions o;
  o.columns = {"1", "2", "3"};
  r = Read(Sphere(9.80665, 300), &s, o);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_EQ(s.size(), 300);
  // A magnetometer of the same shape in uT, gauss or counts reads as before.
  for (const double field : {48.0, 0.5, 170.0}) {
    EXPECT_TRUE(Read(Sphere(field, 300), &s).ok()) << field;
  }
}

TEST(ReaderLayoutTest, StreamingLeavesTheDataAlone) {
  // --apply calibrates a file already fitted: its data is not judged again.
  std::istringstream input(Sphere(9.80665, 50));
  Samples names;
  std::int64_t rows = 0;
  const ReadReport r = internal::read_samples_streaming(
      input, ReadOptions(),
      [&rows](const Eigen::Vector3d&, std::int64_t, double) { return ++rows > 0; },
      &names);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_EQ(rows, 50);
}

}  // namespace
}  // namespace magcal
