#include "magcal/read.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>
#include <string>

namespace magcal {
namespace {

using ::testing::HasSubstr;
using Status = ReadReport::Status;

ReadReport Read(const std::string& text, Samples* samples,
                const ReadOptions& options = ReadOptions()) {
  std::istringstream input(text);
  return read_samples(input, options, samples);
}

// ---------------------------------------------------------------- formats

TEST(ReadTest, ThesisMagXYZHeader) {
  Samples s;
  const ReadReport r = Read("MagX,MagY,MagZ\n1.5,-2,3e1\n4,5,6\n", &s);
  ASSERT_TRUE(r.ok()) << r.message;
  ASSERT_EQ(s.size(), 2);
  EXPECT_DOUBLE_EQ(s.raw(0, 0), 1.5);
  EXPECT_DOUBLE_EQ(s.raw(1, 0), -2.0);
  EXPECT_DOUBLE_EQ(s.raw(2, 0), 30.0);
  EXPECT_EQ(s.column_names[0], "MagX");
  EXPECT_EQ(s.line_numbers, (std::vector<std::int64_t>{2, 3}));
  EXPECT_EQ(r.header_line_number, 1);
  EXPECT_EQ(r.lines_total, 3);
  EXPECT_TRUE(r.message.empty());
}

TEST(ReadTest, SeparatorsAreDetected) {
  for (const std::string text :
       {"1,2,3\n4,5,6\n", "1\t2\t3\n4\t5\t6\n", "1;2;3\n4;5;6\n", "1 2 3\n  4   5\t6  \n",
        "1, 2, 3\n4 ,5 , 6\n", "\"1\",\"2\",\"3\"\n4,5,6\n"}) {
    Samples s;
    const ReadReport r = Read(text, &s);
    ASSERT_TRUE(r.ok()) << text << ": " << r.message;
    ASSERT_EQ(s.size(), 2) << text;
    EXPECT_EQ(s.raw.col(1), Eigen::Vector3d(4, 5, 6)) << text;
  }
}

TEST(ReadTest, SemicolonFilesMayUseDecimalComma) {
  Samples s;
  const ReadReport r = Read("mx;my;mz\n1,5;-2,25;3\n", &s);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_EQ(s.raw.col(0), Eigen::Vector3d(1.5, -2.25, 3));
}

TEST(ReadTest, HeaderNamesAndUnits) {
  struct Case {
    std::string header;
    std::string units;
  };
  for (const Case& c : std::vector<Case>{{"mag_x,mag_y,mag_z", ""},
                                         {"mx,my,mz", ""},
                                         {"MX,MY,MZ", ""},
                                         {"m_x,m_y,m_z", ""},
                                         {"mag_x_uT,mag_y_uT,mag_z_uT", "uT"},
                                         {"mag_x_gauss,mag_y_gauss,mag_z_gauss", "gauss"},
                                         {"Mag X (uT),Mag Y (uT),Mag Z (uT)", "uT"},
                                         {"imu_mag_x_nT,imu_mag_y_nT,imu_mag_z_nT", "nT"},
                                         {"mx[counts],my[counts],mz[counts]", "counts"},
                                         {"mag_x_mG,mag_y_mG,mag_z_mG", "mG"},
                                         {"mag_x_uT,mag_y_gauss,mag_z", ""}}) {
    Samples s;
    const ReadReport r = Read(c.header + "\n1,2,3\n", &s);
    ASSERT_TRUE(r.ok()) << c.header << ": " << r.message;
    EXPECT_EQ(s.units, c.units) << c.header;
    EXPECT_EQ(r.header_line_number, 1) << c.header;
  }
}

TEST(ReadTest, MagnetometerColumnsFoundAmongOthers) {
  Samples s;
  const ReadReport r = Read(
      "t_ms,acc_x,acc_y,acc_z,gyr_x,gyr_y,gyr_z,mag_x_uT,mag_y_uT,mag_z_uT,q\n"
      "1500,0,0,9.8,0,0,0,10,20,30,nan\n"
      "1510,0,0,9.8,0,0,0,11,21,31,nan\n",
      &s);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_EQ(s.raw.col(1), Eigen::Vector3d(11, 21, 31));
  EXPECT_EQ(s.units, "uT");
  ASSERT_EQ(s.time_s.size(), 2u);
  EXPECT_DOUBLE_EQ(s.time_s[1], 1.51);  // "t_ms": milliseconds
  EXPECT_THAT(r.layout, HasSubstr("columns mag_x_uT,mag_y_uT,mag_z_uT (8,9,10)"));
}

// An accelerometer or gyroscope value that is not a usable number costs the sample
// only that sensor's value (NaN), and the message names each such line and field.
TEST(ReadTest, UnusableAccelerometerValuesAreNamed) {
  Samples s;
  const ReadReport r = Read(
      "acc_x,acc_y,acc_z,gyr_x,gyr_y,gyr_z,mag_x,mag_y,mag_z\n"
      "0,0,9.8,0,0,0,10,20,30\n"
      "0,abc,9.8,0,0,0,11,21,31\n"
      "0,0,nan,0,0,0,12,22,32\n"
      "0,0,9.8,0,1e300,0,13,23,33\n",
      &s);
  ASSERT_TRUE(r.ok()) << r.message;
  ASSERT_EQ(s.raw.cols(), 4);
  EXPECT_EQ(s.raw.col(2), Eigen::Vector3d(12, 22, 32));
  EXPECT_TRUE(std::isnan(s.accel(1, 1)));
  EXPECT_TRUE(std::isnan(s.accel(2, 2)));
  EXPECT_EQ(s.accel(2, 1), 9.8);  // the same sample's other axes are kept
  EXPECT_TRUE(std::isnan(s.gyro(1, 3)));
  EXPECT_THAT(r.message, HasSubstr("2 accelerometer values not usable, left out of those "
                                   "samples (line 3: field 2 ('abc') is not a number; "
                                   "line 4: non-finite value in field 3 ('nan'))"));
  EXPECT_THAT(r.message, HasSubstr("1 gyroscope value not usable"));
  EXPECT_THAT(r.message, HasSubstr("line 5: value in field 5 ('1e300') out of range"));
}

TEST(ReadTest, HeaderAxesInAnyOrder) {
  Samples s;
  ASSERT_TRUE(Read("mz,mx,my\n3,1,2\n", &s).ok());
  EXPECT_EQ(s.raw.col(0), Eigen::Vector3d(1, 2, 3));
}

TEST(ReadTest, PreambleBeforeHeader) {
  Samples s;
  const ReadReport r =
      Read("Fs,50.00\nInitialization time,60\nmx,my,mz\n6202,682,4812\n", &s);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_EQ(r.header_line_number, 3);
  EXPECT_EQ(r.lines_skipped, 0);
  EXPECT_EQ(s.line_numbers[0], 4);
  EXPECT_EQ(s.raw.col(0), Eigen::Vector3d(6202, 682, 4812));
}

TEST(ReadTest, NoHeaderThreeOrFourColumns) {
  Samples s;
  ReadReport r = Read("1 2 3\n", &s);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(s.column_names[2], "column 3");
  // Four columns: the first is a timestamp or counter.
  r = Read("0.01,1,2,3\n0.02,4,5,6\n", &s);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(s.raw.col(0), Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(s.column_names[0], "column 2");
}

TEST(ReadTest, FourColumnsWhoseFirstDecreasesAreRefusedNotGuessed) {
  // x, y, z, temperature without a header: column 1 is x, not a time. Taking it for one
  // fitted y, z, temperature, and the fit then blamed the user ("coplanar").
  Samples s;
  ReadReport r = Read(
      "10.35,-2.10,-112.80,21.5\n10.20,-0.60,-112.80,21.5\n"
      "10.50,-0.30,-112.20,21.6\n",
      &s);
  EXPECT_EQ(r.status, Status::kBadColumns);
  EXPECT_EQ(r.message,
            "line 2 has 4 numeric columns and no header, and column 1 decreases there "
            "(from 10.35 on line 1 to 10.20), so it is not a timestamp or counter: "
            "choose the magnetometer columns with --columns (e.g. --columns 1,2,3 when "
            "the 4th is a temperature)");
  EXPECT_EQ(s.size(), 0);
  // Strict or not, and after a skipped line.
  ReadOptions o;
  o.strict = true;
  r = Read("1,1,2,3\n2,4,5,6\n2,7,8,9\n1.5,1,2,3\n", &s, o);
  EXPECT_EQ(r.status, Status::kBadColumns);
  EXPECT_THAT(r.message, HasSubstr("line 4 has 4 numeric columns"));
  r = Read("1,1,2,3\n2,4,5,6\nx,7,8,9\n1.5,1,2,3\n", &s);
  EXPECT_EQ(r.status, Status::kBadColumns);
  EXPECT_THAT(r.message, HasSubstr("from 2 on line 2 to 1.5"));
  // Told which columns, the reader takes them.
  o = ReadOptions();
  o.columns = {"1", "2", "3"};
  r = Read("10.35,-2.10,-112.80,21.5\n10.20,-0.60,-112.80,21.5\n", &s, o);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_EQ(s.raw.col(1), Eigen::Vector3d(10.20, -0.60, -112.80));
  // A counter that repeats (two samples per tick) is still a counter.
  r = Read("7,1,2,3\n7,4,5,6\n8,7,8,9\n", &s);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_EQ(s.size(), 3);
}

TEST(ReadTest, WideFileWithoutHeaderIsRefusedNotGuessed) {
  Samples s;
  const ReadReport r = Read("1,2,3,4,5,6,7,8,9\n", &s);
  EXPECT_EQ(r.status, Status::kBadColumns);
  EXPECT_THAT(r.message, HasSubstr("--columns 7,8,9"));
  EXPECT_EQ(s.size(), 0);
}

TEST(ReadTest, UnrecognisedHeaderGivesNames) {
  Samples s;
  const ReadReport r = Read("a,b,c\n1,2,3\n", &s);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_EQ(s.column_names[1], "b");
}

TEST(ReadTest, ColumnsByNameAndIndex) {
  const std::string text = "t,px,py,pz,bx,by,bz\n0,1,2,3,4,5,6\n";
  Samples s;
  ReadOptions by_name;
  by_name.columns = {"BX", "by", "bz"};
  ReadReport r = Read(text, &s, by_name);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_EQ(s.raw.col(0), Eigen::Vector3d(4, 5, 6));
  ReadOptions by_index;
  by_index.columns = {"2", "3", "4"};
  r = Read(text, &s, by_index);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_EQ(s.raw.col(0), Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(s.column_names[0], "px");
  // Indices work without a header too.
  r = Read("9,8,7,6,5\n", &s, by_index);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_EQ(s.raw.col(0), Eigen::Vector3d(8, 7, 6));
}

// Found by fuzz_read: indices past the width of an unrecognised header read out of
// bounds.
TEST(ReadTest, IndicesWiderThanAnUnrecognisedHeader) {
  Samples s;
  ReadOptions o;
  o.columns = {"2", "3", "4"};
  const ReadReport r = Read("a,b,c\n1,2,3\n0,1,2,3\n", &s, o);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_EQ(s.size(), 1);
  EXPECT_EQ(s.column_names[2], "column 4");
  EXPECT_EQ(r.errors[0].reason, "3 fields, expected at least 4");
}

TEST(ReadTest, BadColumns) {
  Samples s;
  ReadOptions o;
  o.columns = {"qx", "qy", "qz"};
  ReadReport r = Read("mx,my,mz\n1,2,3\n", &s, o);
  EXPECT_EQ(r.status, Status::kBadColumns);
  EXPECT_THAT(r.message, HasSubstr("qx,qy,qz not found"));
  r = Read("1,2,3\n", &s, o);
  EXPECT_EQ(r.status, Status::kBadColumns);

  for (const std::vector<std::string>& bad : {std::vector<std::string>{"1", "2"},
                                              {"1", "b", "c"},
                                              {"0", "1", "2"},
                                              {"1", "1", "2"},
                                              {"a", "A", "b"},
                                              {"", "b", "c"}}) {
    o.columns = bad;
    r = Read("1,2,3\n", &s, o);
    EXPECT_EQ(r.status, Status::kInvalidOptions) << bad.size();
    EXPECT_THAT(r.message, HasSubstr("columns"));
  }
  // Indices past the end of every line: each line is malformed.
  o.columns = {"7", "8", "9"};
  r = Read("1,2,3\n", &s, o);
  EXPECT_EQ(r.status, Status::kNoSamples);
  EXPECT_THAT(r.message, HasSubstr("line 1: 3 fields, expected at least 9"));
}

TEST(ReadTest, ColumnIndexBeyondAnyIntegerIsRefusedNotACrash) {
  // Indices of 20 digits overflowed std::stoull (std::out_of_range crossed the API).
  Samples s;
  ReadOptions o;
  o.columns = {"99999999999999999999", "99999999999999999998", "99999999999999999997"};
  std::string why;
  EXPECT_FALSE(o.Validate(&why));
  const ReadReport r = Read("mx,my,mz\n1,2,3\n", &s, o);
  EXPECT_EQ(r.status, Status::kInvalidOptions);
  EXPECT_THAT(r.message, HasSubstr("columns: index 99999999999999999999 out of range"));
}

TEST(ReadTest, CommentsCrlfBomBlanks) {
  Samples s;
  const ReadReport r = Read(
      "\xEF\xBB\xBF# logged by foo\r\nmx,my,mz\r\n1,2,3 # inline\r\n\r\n# "
      "end\r\n4,5,6\r\n"
      "\r\n  \r\n\n",
      &s);
  ASSERT_TRUE(r.ok()) << r.message;
  ASSERT_EQ(s.size(), 2);
  EXPECT_EQ(s.line_numbers, (std::vector<std::int64_t>{3, 6}));
  EXPECT_EQ(r.lines_skipped, 0);
  EXPECT_EQ(s.column_names[0], "mx");
}

TEST(ReadTest, BomBeforeHeaderName) {
  Samples s;
  const ReadReport r = Read("\xEF\xBB\xBFmag_x,mag_y,mag_z\n1,2,3\n", &s);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r.header_line_number, 1);
}

TEST(ReadTest, OldMacLineEndings) {
  Samples s;
  const ReadReport r = Read("1,2,3\r4,5,6\r", &s);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(s.line_numbers, (std::vector<std::int64_t>{1, 2}));
}

TEST(ReadTest, NoFinalNewline) {
  Samples s;
  ASSERT_TRUE(Read("1,2,3\n4,5,6", &s).ok());
  EXPECT_EQ(s.size(), 2);
}

TEST(ReadTest, NumberSpellings) {
  Samples s;
  const ReadReport r = Read("+1,-2.5e-1,.5\n1e-400,3.,-0\n", &s);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_EQ(s.raw.col(0), Eigen::Vector3d(1, -0.25, 0.5));
  EXPECT_EQ(s.raw.col(1), Eigen::Vector3d(0, 3, 0));  // underflow reads as 0
}

// ---------------------------------------------------------------- bad inputs

TEST(ReadTest, EmptyInput) {
  Samples s;
  const ReadReport r = Read("", &s);
  EXPECT_EQ(r.status, Status::kNoSamples);
  EXPECT_EQ(r.message, "the input is empty");
}

TEST(ReadTest, OnlyCommentsAndBlanks) {
  Samples s;
  const ReadReport r = Read("# nothing\n\n   \n", &s);
  EXPECT_EQ(r.status, Status::kNoSamples);
  EXPECT_THAT(r.message, HasSubstr("only blank lines and comments"));
}

TEST(ReadTest, HeaderOnly) {
  Samples s;
  const ReadReport r = Read("mag_x,mag_y,mag_z\n", &s);
  EXPECT_EQ(r.status, Status::kNoSamples);
  EXPECT_EQ(r.message, "no data after the header on line 1 ('mag_x,mag_y,mag_z')");
}

TEST(ReadTest, TextOnly) {
  Samples s;
  const ReadReport r = Read("hello world\nthis is not a log\n", &s);
  EXPECT_EQ(r.status, Status::kNoSamples);
  EXPECT_THAT(r.message, HasSubstr("no line has 3 numeric fields"));
}

TEST(ReadTest, BinaryGarbage) {
  // Fixed seed: the garbage is the same on every run.
  std::mt19937 rng(7);
  std::string garbage(200000, '\0');
  for (char& c : garbage) c = static_cast<char>(rng() & 0xff);
  Samples s;
  const ReadReport r = Read(garbage, &s);
  EXPECT_EQ(r.status, Status::kNoSamples) << r.message;
  EXPECT_EQ(s.size(), 0);
  EXPECT_FALSE(r.message.empty());
  // The message carries no raw control bytes.
  for (char c : r.message) EXPECT_TRUE(c >= 0x20 && c < 0x7f) << int(c);
}

TEST(ReadTest, Utf16IsNamed) {
  Samples s;
  const ReadReport r = Read(std::string("\xFF\xFEm\0x\0", 6), &s);
  EXPECT_EQ(r.status, Status::kNoSamples);
  EXPECT_THAT(r.message, HasSubstr("UTF-16"));
}

TEST(ReadTest, NonFiniteValuesAreSkipped) {
  Samples s;
  const ReadReport r =
      Read("mx,my,mz\n1,2,3\nnan,2,3\n1,inf,3\n1,2,-Infinity\n4,5,6\n", &s);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(s.size(), 2);
  EXPECT_EQ(r.lines_skipped, 3);
  ASSERT_EQ(r.errors.size(), 3u);
  EXPECT_EQ(r.errors[0].line, 3);
  EXPECT_EQ(r.errors[0].reason, "non-finite value in field 1 ('nan')");
  EXPECT_EQ(r.errors[1].reason, "non-finite value in field 2 ('inf')");
  EXPECT_THAT(r.message,
              HasSubstr("skipped 3 malformed lines (line 3: non-finite value"));
  EXPECT_TRUE(s.raw.allFinite());
}

TEST(ReadTest, AbsurdMagnitudesAreOutOfRange) {
  Samples s;
  const ReadReport r = Read("1,2,3\n1e308,2,3\n1,1e400,3\n1,2,-2e9\n4,5,6\n", &s);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(s.size(), 2);
  ASSERT_EQ(r.errors.size(), 3u);
  EXPECT_EQ(r.errors[0].reason,
            "value in field 1 ('1e308') out of range (|value| > 1e+09)");
  EXPECT_EQ(r.errors[1].reason, "value in field 2 ('1e400') out of range");
  EXPECT_EQ(r.errors[2].line, 4);
  // The limit is an option.
  ReadOptions wide;
  wide.max_abs_value = 1e300;
  EXPECT_EQ(Read("1e308,2,3\n", &s, wide).lines_skipped, 1);
  EXPECT_EQ(Read("1e299,2,3\n", &s, wide).samples_kept, 1);
}

TEST(ReadTest, MissingFieldsAndRaggedCsv) {
  Samples s;
  const ReadReport r = Read("mx,my,mz\n1,2,3\n1,2\n1,,3\n1,2,3,4\n,\nx,y,z\n7,8,9\n", &s);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_EQ(s.size(), 3);  // lines 2, 5 (an extra field is ignored) and 8
  EXPECT_EQ(s.line_numbers, (std::vector<std::int64_t>{2, 5, 8}));
  ASSERT_EQ(r.errors.size(), 4u);
  EXPECT_EQ(r.errors[0].reason, "2 fields, expected at least 3 numeric");
  EXPECT_EQ(r.errors[1].reason, "field 2 ('') is not a number");
  EXPECT_EQ(r.errors[2].reason, "1 field, expected at least 3 numeric");
  EXPECT_EQ(r.errors[3].reason, "field 1 ('x') is not a number");
}

TEST(ReadTest, RepeatedHeaderIsNamed) {
  Samples s;
  const ReadReport r = Read("mx,my,mz\n1,2,3\nmx,my,mz\n4,5,6\n", &s);
  ASSERT_TRUE(r.ok());
  ASSERT_EQ(r.errors.size(), 1u);
  EXPECT_EQ(r.errors[0].reason, "repeated header line");
}

TEST(ReadTest, ShortLinesBeforeDataAreMalformed) {
  Samples s;
  const ReadReport r = Read("1,2\n1,2,3\n", &s);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r.lines_skipped, 1);
  EXPECT_EQ(r.errors[0].reason, "2 fields, expected at least 3 numeric");
}

TEST(ReadTest, OnlyTheFirstFewErrorsAreListed) {
  std::string text = "mx,my,mz\n";
  for (int i = 0; i < 50; ++i) text += "bad\n1,2,3\n";
  Samples s;
  const ReadReport r = Read(text, &s);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r.lines_skipped, 50);
  EXPECT_EQ(r.errors.size(), 5u);
  EXPECT_THAT(r.message, HasSubstr("; 47 more)"));
}

TEST(ReadTest, StrictRefusesAnyMalformedLine) {
  Samples s;
  ReadOptions strict;
  strict.strict = true;
  const ReadReport r = Read("mx,my,mz\n1,2,3\n1,nan,3\n4,5,6\n", &s, strict);
  EXPECT_EQ(r.status, Status::kMalformed);
  EXPECT_THAT(r.message, HasSubstr("line 3: non-finite value in field 2"));
  EXPECT_EQ(s.size(), 0);  // no partial set with an error
  EXPECT_TRUE(Read("mx,my,mz\n1,2,3\n", &s, strict).ok());
}

TEST(ReadTest, HugeLineIsSkippedWithBoundedMemory) {
  // 3 MiB of digits without a newline, then good lines.
  std::string text(3u << 20, '1');
  text += "\n1,2,3\n4,5,6\n";
  Samples s;
  ReadReport r = Read(text, &s);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_EQ(s.size(), 2);
  ASSERT_EQ(r.errors.size(), 1u);
  EXPECT_EQ(r.errors[0].line, 1);
  EXPECT_EQ(r.errors[0].reason, "line longer than 1048576 bytes (max_line_bytes)");
  ReadOptions strict;
  strict.strict = true;
  r = Read(text, &s, strict);
  EXPECT_EQ(r.status, Status::kLimit);
}

TEST(ReadTest, TooManyColumns) {
  Samples s;
  ReadOptions o;
  o.max_columns = 10;
  const ReadReport r = Read("1,2,3\n" + std::string(20, ',') + "\n4,5,6\n", &s, o);
  ASSERT_TRUE(r.ok());
  ASSERT_EQ(r.errors.size(), 1u);
  EXPECT_EQ(r.errors[0].reason, "more than 10 fields (max_columns)");
}

TEST(ReadTest, TooManyColumnsAloneSaysSo) {
  // A wide line or header and nothing else said "only blank lines and comments".
  std::string wide;
  for (int i = 0; i < 5000; ++i) wide += i == 0 ? "1" : ",1";
  std::string header;
  for (int i = 0; i < 5003; ++i) header += (i == 0 ? "c" : ",c") + std::to_string(i);
  for (const std::string& text : {wide + "\n", "# log\n" + header + "\n"}) {
    Samples s;
    const ReadReport r = Read(text, &s);
    EXPECT_EQ(r.status, Status::kNoSamples);
    EXPECT_THAT(r.message, HasSubstr("more than 4096 fields (max_columns)"));
    EXPECT_THAT(r.message, HasSubstr(text[0] == '#' ? "line 2:" : "line 1:"));
  }
}

TEST(ReadTest, MissingFileAndDirectory) {
  Samples s;
  ReadReport r = read_samples("/nonexistent/x.csv", ReadOptions(), &s);
  EXPECT_EQ(r.status, Status::kIoError);
  EXPECT_THAT(r.message, HasSubstr("cannot open '/nonexistent/x.csv'"));
  r = read_samples(std::filesystem::temp_directory_path().string(), ReadOptions(), &s);
  EXPECT_EQ(r.status, Status::kIoError);
  EXPECT_THAT(r.message, HasSubstr("directory"));
}

TEST(ReadTest, TimeColumnDroppedWhenIncomplete) {
  Samples s;
  const ReadReport r = Read("time,mx,my,mz\n0.1,1,2,3\n?,4,5,6\n", &s);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(s.size(), 2);
  EXPECT_TRUE(s.time_s.empty());
  EXPECT_THAT(r.message, HasSubstr("time column dropped"));
}

TEST(ReadTest, HugeMaxSamplesIsRefusedNotACrash) {
  // 2 * max_samples overflowed and vector::reserve(max_samples) threw length_error.
  const std::string text = "mx,my,mz\n1,2,3\n4,5,6\n7,8,9\n";
  for (const std::int64_t huge :
       {std::numeric_limits<std::int64_t>::max(), std::int64_t{1} << 62,
        ReadOptions::kMaxSamplesLimit + 1}) {
    ReadOptions o;
    o.max_samples = huge;
    std::string why;
    EXPECT_FALSE(o.Validate(&why)) << huge;
    EXPECT_THAT(why, HasSubstr("at most 100000000"));
    Samples s;
    const ReadReport r = Read(text, &s, o);
    EXPECT_EQ(r.status, Status::kInvalidOptions) << huge;
    EXPECT_THAT(r.message, HasSubstr("max_samples must be at most 100000000"));
  }
  // The largest accepted value reads a small file whole, allocating for what it holds.
  ReadOptions o;
  o.max_samples = ReadOptions::kMaxSamplesLimit;
  Samples s;
  const ReadReport r = Read(text, &s, o);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_EQ(s.size(), 3);
  EXPECT_FALSE(r.subsampled);
}

// ---------------------------------------------------------------- real files

std::string RealFile(const std::string& name) {
  return std::string(MAGCAL_REAL_DATA_DIR) + "/" + name;
}

struct RealCase {
  std::string file;
  std::int64_t samples;
  std::string units;
  std::string first_column;
  Eigen::Vector3d first;
  std::int64_t first_line;
  bool has_time;
};

// The file stem ("full-sphere_hmc5883l"), as gtest prints the parameter. The suite keeps
// gtest's numeric names (/0, /1...) on purpose: gtest_discover_tests then names each
// ctest test ".../ReadsEverySample/<stem>". With a custom name generator CMake keeps the
// "# GetParam() = <bytes>" comment in the name.
void PrintTo(const RealCase& c, std::ostream* out) {
  *out << std::filesystem::path(c.file).stem().string();
}

class RealDataTest : public ::testing::TestWithParam<RealCase> {};

TEST_P(RealDataTest, ReadsEverySample) {
  const RealCase& c = GetParam();
  const std::string path = RealFile(c.file);
  if (!std::filesystem::exists(path)) GTEST_SKIP() << path << " absent";
  Samples s;
  const ReadReport r = read_samples(path, ReadOptions(), &s);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_EQ(s.size(), c.samples);
  EXPECT_EQ(r.lines_skipped, 0) << r.message;
  EXPECT_EQ(s.units, c.units);
  EXPECT_EQ(s.column_names[0], c.first_column);
  EXPECT_EQ(s.raw.col(0), c.first);
  EXPECT_EQ(s.line_numbers[0], c.first_line);
  EXPECT_EQ(!s.time_s.empty(), c.has_time);
  EXPECT_TRUE(s.raw.allFinite());
}

INSTANTIATE_TEST_SUITE_P(
    Files, RealDataTest,
    ::testing::Values(
        RealCase{"broad_trial21/21_undisturbed_fast_combined_mag.csv",
                 53612,
                 "uT",
                 "mag_x_uT",
                 {-0.48408, 14.64445, -40.75772},
                 2,
                 false},
        RealCase{"broad_trial21/21_undisturbed_fast_combined_imu_dec4.csv",
                 13403,
                 "uT",
                 "mag_x_uT",
                 {-0.484083, 14.644446, -40.757723},
                 2,
                 true},
        RealCase{"counts_ellipsoid_fit_python/mag_out.txt",
                 347,
                 "",
                 "column 1",
                 {-163, 64, 1},
                 1,
                 false},
        RealCase{"hmc5843_magcal/mag.txt",
                 25599,
                 "",
                 "column 1",
                 {0.03846154, -0.3161539, -0.4246154},
                 1,
                 false},
        RealCase{"hmc5883l_sensor_fusion/full-sphere_hmc5883l.csv",
                 8190,
                 "gauss",
                 "mag_x_gauss",
                 {0.241284, -0.337615, -0.388991},
                 2,
                 true},
        RealCase{"hmc5883l_sensor_fusion/pan-along-z-pointing-up_hmc5883l.csv",
                 1962,
                 "gauss",
                 "mag_x_gauss",
                 {0.226606, -0.325688, -0.395413},
                 2,
                 true},
        RealCase{"hmc5883l_sensor_fusion/roll-and-tilt-at-45-90_hmc5883l.csv",
                 2836,
                 "gauss",
                 "mag_x_gauss",
                 {0.218349, -0.231193, -0.427523},
                 2,
                 true},
        RealCase{
            "hmc5883l_sensor_fusion/rotate-ccw-around-x-pointing-forward_hmc5883l.csv",
            1865,
            "gauss",
            "mag_x_gauss",
            {0.252294, -0.288073, -0.396330},
            2,
            true},
        RealCase{"qmc5883l_gy273/filtered_raw_data.csv",
                 22745,
                 "",
                 "mx",
                 {6202, 682, 4812},
                 4,
                 false},
        RealCase{"qmc5883l_gy273/noisy_raw_data.csv",
                 22743,
                 "",
                 "mx",
                 {6242, 980, 3872},
                 4,
                 false}));

TEST(RealDataTest, AccelerometerFileHasNoMagnetometerColumns) {
  // It got the suggestion "--columns 5,6,7", the gyroscope's columns.
  const std::string path = RealFile("hmc5883l_sensor_fusion/full-sphere_mpu6050.csv");
  if (!std::filesystem::exists(path)) GTEST_SKIP() << path << " absent";
  Samples s;
  const ReadReport r = read_samples(path, ReadOptions(), &s);
  EXPECT_EQ(r.status, Status::kBadColumns);
  EXPECT_EQ(
      r.message,
      "no magnetometer columns: found accelerometer acc_x_g,acc_y_g,acc_z_g (2,3,4) "
      "and gyroscope gyr_x_dps,gyr_y_dps,gyr_z_dps (5,6,7) in the header on line 1 "
      "('t_s,acc_x_g,acc_y_g,...'); with its time column it is an accelerometer log "
      "of its own: read the magnetometer's log, with this one as --accel FILE");
  ASSERT_EQ(r.sensor_columns.size(), 2u);
  EXPECT_EQ(r.sensor_columns[0].units, "g");
  EXPECT_EQ(r.sensor_columns[1].units, "deg/s");
  EXPECT_FALSE(r.sensor_columns[0].used);
}

// BROAD's IMU files read with no options: the magnetometer from mag_*, the accelerometer
// from acc_*, the gyroscope from gyr_*, the optical quaternion and the flag left alone.
TEST(RealDataTest, BroadImuFilesGiveAccelerometerAndGyroscope) {
  for (const std::string file :
       {"broad_trial02/02_undisturbed_slow_rotation_B_imu_dec4.csv",
        "broad_trial21/21_undisturbed_fast_combined_imu_dec4.csv"}) {
    const std::string path = RealFile(file);
    if (!std::filesystem::exists(path)) GTEST_SKIP() << path << " absent";
    Samples s;
    const ReadReport r = read_samples(path, ReadOptions(), &s);
    ASSERT_TRUE(r.ok()) << r.message;
    EXPECT_TRUE(r.message.empty()) << r.message;
    EXPECT_EQ(s.column_names[0], "mag_x_uT");
    EXPECT_EQ(s.accel_column_names,
              (std::array<std::string, 3>{"acc_x_mps2", "acc_y_mps2", "acc_z_mps2"}));
    EXPECT_EQ(s.gyro_column_names,
              (std::array<std::string, 3>{"gyr_x_radps", "gyr_y_radps", "gyr_z_radps"}));
    EXPECT_EQ(s.accel_units, "m/s^2");
    EXPECT_EQ(s.gyro_units, "rad/s");
    ASSERT_EQ(s.accel.cols(), s.size());
    ASSERT_EQ(s.gyro.cols(), s.size());
    EXPECT_TRUE(s.accel.allFinite());
    EXPECT_TRUE(s.gyro.allFinite());
    // The first line's values (SOURCE.txt's header row shows them).
    EXPECT_GT(s.accel(2, 0), 9.6);
    EXPECT_LT(s.accel(2, 0), 9.9);
    ASSERT_EQ(r.sensor_columns.size(), 3u);
    for (const SensorColumns& c : r.sensor_columns) EXPECT_TRUE(c.used);
    EXPECT_THAT(r.layout, HasSubstr("; accelerometer acc_x_mps2,acc_y_mps2,acc_z_mps2 "
                                    "(2,3,4) m/s^2; gyroscope gyr_x_radps,gyr_y_radps,"
                                    "gyr_z_radps (5,6,7) rad/s"));
  }
}

// The magnetometer-only recordings carry no accelerometer.
TEST(RealDataTest, MagnetometerOnlyFilesHaveNoAccelerometer) {
  for (const std::string file :
       {"hmc5883l_sensor_fusion/full-sphere_hmc5883l.csv",
        "qmc5883l_gy273/noisy_raw_data.csv", "hmc5843_magcal/mag.txt",
        "counts_ellipsoid_fit_python/mag_out.txt",
        "broad_trial21/21_undisturbed_fast_combined_mag.csv"}) {
    const std::string path = RealFile(file);
    if (!std::filesystem::exists(path)) GTEST_SKIP() << path << " absent";
    Samples s;
    const ReadReport r = read_samples(path, ReadOptions(), &s);
    ASSERT_TRUE(r.ok()) << file << ": " << r.message;
    EXPECT_FALSE(s.has_accel()) << file;
    EXPECT_FALSE(s.has_gyro()) << file;
    EXPECT_EQ(s.accel.rows(), 3);
    EXPECT_EQ(s.accel_column_names[0], "") << file;
  }
}

TEST(RealDataTest, QmcSubsampleKeepsTheRequestedCount) {
  const std::string path = RealFile("qmc5883l_gy273/noisy_raw_data.csv");
  if (!std::filesystem::exists(path)) GTEST_SKIP() << path << " absent";
  ReadOptions o;
  o.max_samples = 2000;
  Samples s;
  const ReadReport r = read_samples(path, o, &s);
  ASSERT_TRUE(r.ok()) << r.message;
  EXPECT_EQ(r.samples_read, 22743);
  EXPECT_EQ(s.size(), 2000);
}

}  // namespace
}  // namespace magcal
