// Protocol 3: the $IMU line (accelerometer and gyroscope of a framed sample).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <limits>
#include <memory>
#include <random>
#include <string>

#include "magcal/protocol.h"

namespace magcal {
namespace {

// A framed line with a correct checksum around `body`, computed here independently of
// magcal_protocol_checksum.
std::string Frame(const std::string& body) {
  unsigned sum = 0;
  for (const char c : body) sum ^= static_cast<unsigned char>(c);
  char hex[3];
  std::snprintf(hex, sizeof hex, "%02X", sum);
  return "$" + body + "*" + hex;
}

magcal_inertial Inertial(std::uint32_t seq, std::initializer_list<float> accel,
                         std::initializer_list<float> gyro) {
  magcal_inertial inertial{};
  inertial.seq = seq;
  int i = 0;
  for (const float v : accel) inertial.accel[i++] = v;
  i = 0;
  for (const float v : gyro) inertial.gyro[i++] = v;
  return inertial;
}

std::string Format(const magcal_inertial& inertial) {
  char buffer[MAGCAL_PROTOCOL_MAX_INERTIAL_FORMATTED + 1];
  const size_t n = magcal_protocol_format_inertial(buffer, sizeof buffer, &inertial);
  return std::string(buffer, n);
}

std::string WithoutTerminator(const std::string& line) {
  EXPECT_GE(line.size(), 2u);
  EXPECT_EQ(line.substr(line.size() - 2), "\r\n");
  return line.substr(0, line.size() - 2);
}

struct Parsed {
  magcal_line_kind kind;
  magcal_inertial inertial;
};

// From an exactly sized heap copy, so that ASan catches any read past the end.
Parsed Parse(const std::string& text) {
  std::unique_ptr<char[]> copy(new char[text.size() + 1]);
  std::memcpy(copy.get(), text.data(), text.size());
  Parsed parsed{};
  parsed.inertial.seq = 7;
  parsed.kind = magcal_protocol_parse_inertial(text.empty() ? nullptr : copy.get(),
                                               text.size(), &parsed.inertial);
  return parsed;
}

magcal_line_kind Kind(const std::string& text) {
  std::unique_ptr<char[]> copy(new char[text.size() + 1]);
  std::memcpy(copy.get(), text.data(), text.size());
  magcal_sample sample{};
  return magcal_protocol_parse(copy.get(), text.size(), &sample);
}

TEST(ProtocolInertial, LineIsWrittenAsDocumented) {
  EXPECT_EQ(Format(Inertial(17, {0.1234f, -9.80665f, 0.0f}, {0.01234f, -0.00004f, 1.5f})),
            Frame("IMU,17,0.123,-9.807,0.000,0.0123,0.0000,1.5000") + "\r\n");
  // The longest line fits the declared maximum exactly.
  const std::string longest = Format(
      Inertial(4294967295u, {-1000.0f, -1000.0f, -1000.0f}, {-100.0f, -100.0f, -100.0f}));
  EXPECT_EQ(longest.size(), static_cast<size_t>(MAGCAL_PROTOCOL_MAX_INERTIAL_FORMATTED));
  EXPECT_LE(longest.size(), MAGCAL_PROTOCOL_MAX_LINE + 2u);
  EXPECT_STREQ(magcal_line_kind_name(MAGCAL_LINE_INERTIAL), "inertial");
}

TEST(ProtocolInertial, FormatRefusesWhatItCannotWriteWithoutTouchingTheBuffer) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  for (const magcal_inertial& bad :
       {Inertial(1, {nan, 0, 0}, {0, 0, 0}), Inertial(1, {0, 0, 1000.1f}, {0, 0, 0}),
        Inertial(1, {0, 0, 0}, {0, -inf, 0}), Inertial(1, {0, 0, 0}, {100.01f, 0, 0})}) {
    char buffer[MAGCAL_PROTOCOL_MAX_INERTIAL_FORMATTED + 1] = "untouched";
    EXPECT_EQ(magcal_protocol_format_inertial(buffer, sizeof buffer, &bad), 0u);
    EXPECT_STREQ(buffer, "untouched");
  }
  const magcal_inertial good = Inertial(1, {0, 0, 9.8f}, {0, 0, 0});
  char tiny[20] = "untouched";
  EXPECT_EQ(magcal_protocol_format_inertial(tiny, sizeof tiny, &good), 0u);
  EXPECT_STREQ(tiny, "untouched");
}

TEST(ProtocolInertial, ParsesBackWithinTheWrittenDecimals) {
  std::mt19937 random(20261215);
  std::uniform_real_distribution<float> accel(-MAGCAL_PROTOCOL_MAX_ACCEL,
                                              MAGCAL_PROTOCOL_MAX_ACCEL);
  std::uniform_real_distribution<float> gyro(-MAGCAL_PROTOCOL_MAX_GYRO,
                                             MAGCAL_PROTOCOL_MAX_GYRO);
  std::uniform_int_distribution<std::uint32_t> seq;
  for (int trial = 0; trial < 20000; ++trial) {
    // Near-typical magnitudes as often as the extremes.
    const float scale = trial % 2 == 0 ? 1.0f : 0.02f;
    const magcal_inertial sent =
        Inertial(seq(random),
                 {scale * accel(random), scale * accel(random), scale * accel(random)},
                 {scale * gyro(random), scale * gyro(random), scale * gyro(random)});
    const std::string line = WithoutTerminator(Format(sent));
    const Parsed parsed = Parse(line);
    ASSERT_EQ(parsed.kind, MAGCAL_LINE_INERTIAL) << line;
    EXPECT_EQ(parsed.inertial.seq, sent.seq);
    for (int i = 0; i < 3; ++i) {
      // Half a unit of the last decimal, plus the float rounding of the value scaled to
      // an integer (2^-24 relative) and of the parse.
      EXPECT_NEAR(parsed.inertial.accel[i], sent.accel[i],
                  0.5e-3 + 2.0 * std::fabs(sent.accel[i]) / (1 << 24))
          << line;
      EXPECT_NEAR(parsed.inertial.gyro[i], sent.gyro[i],
                  0.5e-4 + 2.0 * std::fabs(sent.gyro[i]) / (1 << 24))
          << line;
    }
    // Formatting what was read gives the same text.
    ASSERT_EQ(WithoutTerminator(Format(parsed.inertial)), line);
  }
}

TEST(ProtocolInertial, MalformedLinesHaveTheirKinds) {
  const struct {
    std::string line;
    magcal_line_kind kind;
  } cases[] = {
      {Frame("IMU,1,0,0,9.8,0,0"), MAGCAL_LINE_BAD_SYNTAX},        // a value short
      {Frame("IMU,1,0,0,9.8,0,0,0,7"), MAGCAL_LINE_BAD_SYNTAX},    // a value over
      {Frame("IMU,,0,0,9.8,0,0,0"), MAGCAL_LINE_BAD_SYNTAX},       // no seq
      {Frame("IMU,-1,0,0,9.8,0,0,0"), MAGCAL_LINE_BAD_SYNTAX},     // seq is unsigned
      {Frame("IMU,1,0,0,9.8,0,0,x"), MAGCAL_LINE_BAD_SYNTAX},      // not a number
      {Frame("IMU,1, 0,0,9.8,0,0,0"), MAGCAL_LINE_BAD_SYNTAX},     // no blanks in a frame
      {Frame("IMUX,1,0,0,9.8,0,0,0"), MAGCAL_LINE_BAD_SYNTAX},     // no such line
      {Frame("IMU,1,nan,0,9.8,0,0,0"), MAGCAL_LINE_BAD_VALUE},     // not finite
      {Frame("IMU,1,0,0,1000.5,0,0,0"), MAGCAL_LINE_BAD_VALUE},    // beyond 1000 m/s^2
      {Frame("IMU,1,0,0,9.8,0,0,-100.5"), MAGCAL_LINE_BAD_VALUE},  // beyond 100 rad/s
      {Frame("IMU,1,0,0,9.8,0,0,0").substr(0, 8) + "5" +
           Frame("IMU,1,0,0,9.8,0,0,0").substr(9),
       MAGCAL_LINE_BAD_CHECKSUM},
      {"$IMU,1,0,0,9.8,0,0,0*00", MAGCAL_LINE_BAD_CHECKSUM},
  };
  for (const auto& c : cases) {
    EXPECT_EQ(Parse(c.line).kind, c.kind) << c.line;
    EXPECT_EQ(Kind(c.line), c.kind) << c.line;
  }
  // Only an inertial line fills *out.
  const Parsed magnetometer = Parse(Frame("MAG,3,1,2,3"));
  EXPECT_EQ(magnetometer.kind, MAGCAL_LINE_SAMPLE);
  EXPECT_EQ(magnetometer.inertial.seq, 7u);
  // Blanks around the frame are allowed, as for $MAG; exponents too.
  const Parsed spaced = Parse("  " + Frame("IMU,5,1e-3,0,9.8,0,0,-2.5E-1") + " \r");
  ASSERT_EQ(spaced.kind, MAGCAL_LINE_INERTIAL);
  EXPECT_EQ(spaced.inertial.seq, 5u);
  EXPECT_FLOAT_EQ(spaced.inertial.accel[0], 0.001f);
  EXPECT_FLOAT_EQ(spaced.inertial.gyro[2], -0.25f);
}

TEST(ProtocolInertial, EveryPrefixIsPartial) {
  for (const magcal_inertial& inertial :
       {Inertial(123456, {-0.12f, 9.81f, -1.5f}, {0.0012f, -0.5f, 3.25f}),
        Inertial(4294967295u, {-1000.0f, 1000.0f, 0.0f}, {-100.0f, 100.0f, 0.0f})}) {
    const std::string text = WithoutTerminator(Format(inertial));
    ASSERT_EQ(Kind(text), MAGCAL_LINE_INERTIAL) << text;
    for (size_t n = 1; n < text.size(); ++n) {
      EXPECT_EQ(Kind(text.substr(0, n)), MAGCAL_LINE_PARTIAL) << text.substr(0, n);
    }
  }
}

TEST(ProtocolInertial, EarlierVersionsLinesParseAsBefore) {
  // Protocol 3 adds $IMU; what a protocol 1 or 2 device sends reads the same.
  EXPECT_EQ(MAGCAL_PROTOCOL_VERSION, 3);
  magcal_sample sample{};
  const std::string mag = Frame("MAG,17,-12.34,5.60,-40.15");
  ASSERT_EQ(magcal_protocol_parse(mag.data(), mag.size(), &sample), MAGCAL_LINE_SAMPLE);
  EXPECT_EQ(sample.seq, 17u);
  EXPECT_FLOAT_EQ(sample.z, -40.15f);
  EXPECT_EQ(Kind("-12.34,5.60,-40.15"), MAGCAL_LINE_SAMPLE);
  EXPECT_EQ(Kind(Frame("CALP,1500,83,100")), MAGCAL_LINE_CALIBRATION);
  EXPECT_EQ(Kind("# magcal firmware: protocol 2"), MAGCAL_LINE_MESSAGE);
  // An $IMU line is never taken for a magnetometer sample.
  EXPECT_EQ(Kind(Frame("IMU,1,1,2,3")), MAGCAL_LINE_BAD_SYNTAX);
}

TEST(ProtocolInertial, SingleByteCorruptionNeverYieldsAWrongLine) {
  const std::string line = WithoutTerminator(
      Format(Inertial(42, {0.25f, -9.75f, 1.125f}, {0.5f, -0.25f, 2.0f})));
  for (size_t i = 0; i < line.size(); ++i) {
    for (int byte = 1; byte < 256; ++byte) {
      if (static_cast<char>(byte) == line[i] || byte == '\n') continue;
      std::string corrupted = line;
      corrupted[i] = static_cast<char>(byte);
      const Parsed parsed = Parse(corrupted);
      if (parsed.kind != MAGCAL_LINE_INERTIAL) continue;
      // Only blanks before the '$' or after the checksum leave the line valid.
      EXPECT_EQ(WithoutTerminator(Format(parsed.inertial)), line) << corrupted;
    }
  }
}

}  // namespace
}  // namespace magcal
