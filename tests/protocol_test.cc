#include "magcal/protocol.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <memory>
#include <random>
#include <set>
#include <string>

namespace magcal {
namespace {

constexpr std::uint32_t kSeed = 20261213;
constexpr int kTrials = 20000;

struct Parsed {
  magcal_line_kind kind;
  magcal_sample sample;
};

// Parses from an exactly sized heap copy, so that ASan catches any read past the end.
Parsed Parse(const std::string& line) {
  std::unique_ptr<char[]> copy(new char[line.size() + 1]);
  std::memcpy(copy.get(), line.data(), line.size());
  Parsed parsed;
  parsed.sample = magcal_sample{-1.0f, -1.0f, -1.0f, 7u, -1};
  parsed.kind = magcal_protocol_parse(line.empty() ? nullptr : copy.get(), line.size(),
                                      &parsed.sample);
  return parsed;
}

magcal_line_kind Kind(const std::string& line) { return Parse(line).kind; }

// A framed line with a correct checksum around `body`, computed here independently of
// magcal_protocol_checksum.
std::string Frame(const std::string& body) {
  unsigned sum = 0;
  for (const char c : body) sum ^= static_cast<unsigned char>(c);
  char hex[3];
  std::snprintf(hex, sizeof hex, "%02X", sum);
  return "$" + body + "*" + hex;
}

std::string FormatPlain(float x, float y, float z) {
  char buffer[MAGCAL_PROTOCOL_MAX_FORMATTED + 1];
  const size_t n = magcal_protocol_format_plain(buffer, sizeof buffer, x, y, z);
  return std::string(buffer, n);
}

std::string FormatFramed(std::uint32_t seq, float x, float y, float z) {
  char buffer[MAGCAL_PROTOCOL_MAX_FORMATTED + 1];
  const size_t n = magcal_protocol_format_framed(buffer, sizeof buffer, seq, x, y, z);
  return std::string(buffer, n);
}

std::string WithoutTerminator(const std::string& line) {
  EXPECT_GE(line.size(), 2u);
  EXPECT_EQ(line.substr(line.size() - 2), "\r\n");
  return line.substr(0, line.size() - 2);
}

TEST(ProtocolFormat, PlainHasTwoDecimalsAndCrLf) {
  EXPECT_EQ(FormatPlain(-12.34f, 5.6f, -40.15f), "-12.34,5.60,-40.15\r\n");
  EXPECT_EQ(FormatPlain(0.0f, 1.0f, -1.0f), "0.00,1.00,-1.00\r\n");
  EXPECT_EQ(FormatPlain(0.05f, -0.05f, 123456.78f), "0.05,-0.05,123456.78\r\n");
}

TEST(ProtocolFormat, RoundsHalfAwayFromZeroAndDropsNegativeZero) {
  // 0.125 and 0.375 are exact in binary, so these are true ties.
  EXPECT_EQ(FormatPlain(0.125f, -0.125f, 0.375f), "0.13,-0.13,0.38\r\n");
  EXPECT_EQ(FormatPlain(-0.004f, -0.0f, 0.004f), "0.00,0.00,0.00\r\n");
}

TEST(ProtocolFormat, FramedMatchesAnIndependentChecksum) {
  EXPECT_EQ(FormatFramed(7, -12.34f, 5.6f, -40.15f),
            Frame("MAG,7,-12.34,5.60,-40.15") + "\r\n");
  EXPECT_EQ(FormatFramed(0, 0.0f, 0.0f, 0.0f), Frame("MAG,0,0.00,0.00,0.00") + "\r\n");
}

TEST(ProtocolFormat, LongestLineFitsTheDeclaredMaximum) {
  const std::string longest =
      FormatFramed(UINT32_MAX, -MAGCAL_PROTOCOL_MAX_VALUE, -MAGCAL_PROTOCOL_MAX_VALUE,
                   -MAGCAL_PROTOCOL_MAX_VALUE);
  EXPECT_EQ(longest.size(), size_t{MAGCAL_PROTOCOL_MAX_FORMATTED});
  EXPECT_EQ(longest,
            Frame("MAG,4294967295,-1000000.00,-1000000.00,-1000000.00") + "\r\n");
  EXPECT_LE(longest.size() - 2, size_t{MAGCAL_PROTOCOL_MAX_LINE});
}

TEST(ProtocolFormat, RefusesWhatDoesNotFitWithoutTouchingTheBuffer) {
  const std::string expected = "1.00,2.00,3.00\r\n";
  char buffer[64];
  std::memset(buffer, 'q', sizeof buffer);
  EXPECT_EQ(magcal_protocol_format_plain(buffer, expected.size(), 1, 2, 3), 0u);
  for (const char c : buffer) ASSERT_EQ(c, 'q');
  EXPECT_EQ(magcal_protocol_format_plain(buffer, 0, 1, 2, 3), 0u);
  EXPECT_EQ(magcal_protocol_format_plain(nullptr, 64, 1, 2, 3), 0u);
  // Exactly enough room: the line and its NUL.
  EXPECT_EQ(magcal_protocol_format_plain(buffer, expected.size() + 1, 1, 2, 3),
            expected.size());
  EXPECT_EQ(std::string(buffer), expected);
}

TEST(ProtocolFormat, RefusesNonFiniteAndOutOfRangeValues) {
  const float kNan = std::numeric_limits<float>::quiet_NaN();
  const float kInf = std::numeric_limits<float>::infinity();
  char buffer[64];
  EXPECT_EQ(magcal_protocol_format_plain(buffer, sizeof buffer, kNan, 0, 0), 0u);
  EXPECT_EQ(magcal_protocol_format_plain(buffer, sizeof buffer, 0, -kInf, 0), 0u);
  EXPECT_EQ(magcal_protocol_format_framed(buffer, sizeof buffer, 1, 0, 0, kInf), 0u);
  EXPECT_EQ(magcal_protocol_format_plain(buffer, sizeof buffer, 1.01e6f, 0, 0), 0u);
  EXPECT_GT(magcal_protocol_format_plain(buffer, sizeof buffer, 1e6f, 0, 0), 0u);
}

TEST(ProtocolParse, PlainSample) {
  const Parsed parsed = Parse("-12.34,5.60,-40.15");
  ASSERT_EQ(parsed.kind, MAGCAL_LINE_SAMPLE);
  EXPECT_EQ(parsed.sample.x, -12.34f);
  EXPECT_EQ(parsed.sample.y, 5.6f);
  EXPECT_EQ(parsed.sample.z, -40.15f);
  EXPECT_EQ(parsed.sample.has_seq, 0);
  EXPECT_EQ(parsed.sample.seq, 0u);
}

TEST(ProtocolParse, PlainAcceptsCrSpacesSignsAndExponents) {
  const Parsed parsed = Parse("  +1.5e1 ,\t-2 , .25e-1\r");
  ASSERT_EQ(parsed.kind, MAGCAL_LINE_SAMPLE);
  EXPECT_EQ(parsed.sample.x, 15.0f);
  EXPECT_EQ(parsed.sample.y, -2.0f);
  EXPECT_EQ(parsed.sample.z, 0.025f);
  EXPECT_EQ(Kind("1.,2.,3."), MAGCAL_LINE_SAMPLE);
}

TEST(ProtocolParse, FramedSample) {
  const Parsed parsed = Parse(Frame("MAG,4294967295,1.00,-2.50,3.25") + "\r");
  ASSERT_EQ(parsed.kind, MAGCAL_LINE_SAMPLE);
  EXPECT_EQ(parsed.sample.x, 1.0f);
  EXPECT_EQ(parsed.sample.y, -2.5f);
  EXPECT_EQ(parsed.sample.z, 3.25f);
  EXPECT_EQ(parsed.sample.has_seq, 1);
  EXPECT_EQ(parsed.sample.seq, 4294967295u);
  // Lower-case checksum digits and whitespace around the frame are tolerated.
  std::string lower = Frame("MAG,1,1,2,3");
  ASSERT_EQ(lower.substr(lower.size() - 2), "4A");
  lower.back() = 'a';
  EXPECT_EQ(Kind(" " + lower + "  "), MAGCAL_LINE_SAMPLE) << lower;
}

TEST(ProtocolParse, ClassifiesEachKind) {
  struct Case {
    std::string line;
    magcal_line_kind kind;
  };
  const Case cases[] = {
      {"", MAGCAL_LINE_EMPTY},
      {"\r", MAGCAL_LINE_EMPTY},
      {" \t ", MAGCAL_LINE_EMPTY},
      {"# MPU-9250 ready, units uT", MAGCAL_LINE_MESSAGE},
      {"  #", MAGCAL_LINE_MESSAGE},
      {"MagX,MagY,MagZ", MAGCAL_LINE_BAD_SYNTAX},
      {"1,2,3,4", MAGCAL_LINE_BAD_SYNTAX},
      {"1,,3", MAGCAL_LINE_BAD_SYNTAX},
      {",2,3", MAGCAL_LINE_BAD_SYNTAX},
      {"1;2;3", MAGCAL_LINE_BAD_SYNTAX},
      {"1,2,3x", MAGCAL_LINE_BAD_SYNTAX},
      {"1 2,3,4", MAGCAL_LINE_BAD_SYNTAX},
      {"1,2,3\r\r", MAGCAL_LINE_BAD_SYNTAX},
      {std::string("1,2\0,3", 6), MAGCAL_LINE_BAD_SYNTAX},
      {"\xff\xfe garbage", MAGCAL_LINE_BAD_SYNTAX},
      {"e5,1,2", MAGCAL_LINE_BAD_SYNTAX},
      {"nan,0,0", MAGCAL_LINE_BAD_VALUE},
      {"0,-inf,0", MAGCAL_LINE_BAD_VALUE},
      {"0,0,+Infinity", MAGCAL_LINE_BAD_VALUE},
      {"1e9,0,0", MAGCAL_LINE_BAD_VALUE},
      {"1000000.01,0,0", MAGCAL_LINE_BAD_VALUE},
      {"0,0,1e99999999999999", MAGCAL_LINE_BAD_VALUE},
      {"12345678901234567890123,0,0", MAGCAL_LINE_BAD_VALUE},
      {"1000000,-1000000,0", MAGCAL_LINE_SAMPLE},
      {"1e-99999999999,0,0", MAGCAL_LINE_SAMPLE},
      {"0.000000000000000000000000000000012345,0,0", MAGCAL_LINE_SAMPLE},
      {"1", MAGCAL_LINE_PARTIAL},
      {"1,2", MAGCAL_LINE_PARTIAL},
      {"1,2,", MAGCAL_LINE_PARTIAL},
      {"1,2,-", MAGCAL_LINE_PARTIAL},
      {"1,2,3e", MAGCAL_LINE_PARTIAL},
      {"$", MAGCAL_LINE_PARTIAL},
      {"$MA", MAGCAL_LINE_PARTIAL},
      {"$MAG,12,1.00,2", MAGCAL_LINE_PARTIAL},
      {"$MAG,12,1.00,2.00,3.00*", MAGCAL_LINE_PARTIAL},
      {"$MAG,12,1.00,2.00,3.00*4", MAGCAL_LINE_PARTIAL},
      {"$MAG,12*", MAGCAL_LINE_BAD_SYNTAX},
      {"$MAG,12,1.00,2.00,3.00*G", MAGCAL_LINE_BAD_SYNTAX},
      {"$MAG,12,1.00,2.00,3.00*ZZ", MAGCAL_LINE_BAD_SYNTAX},
      {"$GPGGA,1,2", MAGCAL_LINE_BAD_SYNTAX},
      {"$MAG,12,1.00,2.00,3.00*00", MAGCAL_LINE_BAD_CHECKSUM},
      {Frame("MAG,12,1.00,2.00,3.00") + "x", MAGCAL_LINE_BAD_SYNTAX},
      {Frame("MAG,12,1.00,2.00"), MAGCAL_LINE_BAD_SYNTAX},  // short, but sent that way
      {Frame("MAG,12,1.00,2.00,3.00,4"), MAGCAL_LINE_BAD_SYNTAX},
      {Frame("MAG,12, 1.00,2.00,3.00"), MAGCAL_LINE_BAD_SYNTAX},  // no spaces in frames
      {Frame("MAG,-1,1.00,2.00,3.00"), MAGCAL_LINE_BAD_SYNTAX},
      {Frame("MAG,4294967296,1.00,2.00,3.00"), MAGCAL_LINE_BAD_SYNTAX},
      {Frame("MAG,,1.00,2.00,3.00"), MAGCAL_LINE_BAD_SYNTAX},
      {Frame("mag,1,1.00,2.00,3.00"), MAGCAL_LINE_BAD_SYNTAX},
      {Frame("MAG,1,nan,2.00,3.00"), MAGCAL_LINE_BAD_VALUE},
      {Frame("MAG,1,2e6,2.00,3.00"), MAGCAL_LINE_BAD_VALUE},
      {Frame("MAG,00000000001,1,2,3"), MAGCAL_LINE_BAD_SYNTAX},  // 11 digits
      {Frame("MAG,0000000001,1,2,3"), MAGCAL_LINE_SAMPLE},
  };
  for (const Case& c : cases) {
    EXPECT_EQ(Kind(c.line), c.kind)
        << "line \"" << c.line << "\": got " << magcal_line_kind_name(Kind(c.line))
        << ", expected " << magcal_line_kind_name(c.kind);
  }
}

TEST(ProtocolParse, SampleIsUntouchedUnlessASampleAndMayBeNull) {
  const Parsed parsed = Parse("1,2");
  EXPECT_EQ(parsed.kind, MAGCAL_LINE_PARTIAL);
  EXPECT_EQ(parsed.sample.x, -1.0f);
  EXPECT_EQ(parsed.sample.seq, 7u);
  EXPECT_EQ(magcal_protocol_parse("1,2,3", 5, nullptr), MAGCAL_LINE_SAMPLE);
  const std::string framed = Frame("MAG,1,1,2,3");
  EXPECT_EQ(magcal_protocol_parse(framed.data(), framed.size(), nullptr),
            MAGCAL_LINE_SAMPLE);
}

TEST(ProtocolParse, LengthLimitExcludesTheCarriageReturn) {
  const std::string longest =
      "1," + std::string(MAGCAL_PROTOCOL_MAX_LINE - 4, '0') + ",3";
  ASSERT_EQ(longest.size(), size_t{MAGCAL_PROTOCOL_MAX_LINE});
  EXPECT_EQ(Kind(longest), MAGCAL_LINE_SAMPLE);
  EXPECT_EQ(Kind(longest + "\r"), MAGCAL_LINE_SAMPLE);
  EXPECT_EQ(Kind(longest + "0"), MAGCAL_LINE_TOO_LONG);
  EXPECT_EQ(Kind(longest + "0\r"), MAGCAL_LINE_TOO_LONG);
  EXPECT_EQ(Kind(std::string(MAGCAL_PROTOCOL_MAX_LINE + 1, ' ')), MAGCAL_LINE_TOO_LONG);
  EXPECT_EQ(Kind("#" + std::string(MAGCAL_PROTOCOL_MAX_LINE, 'm')), MAGCAL_LINE_TOO_LONG);
}

// Two decimals round-trip: the parser returns the float v nearest to the decimal text d
// (what strtof returns) and the formatter writes d back, for |v| < 2^16 = 65536. There
// the float spacing s is at most 2^-8, |v - d| <= s / 2, so 100 v is within 50 s of
// 100 d in hundredths, and the float product rounds by at most 64 s / 2 more: in all
// 82 s <= 0.32 < 0.5, so rounding to the nearest hundredth recovers d. (Above 2^16 a
// float's 24 bits no longer carry every hundredth: docs/protocol.md.)
TEST(ProtocolProperty, FormatParseRoundTrips) {
  std::mt19937 random(kSeed);
  // Up to 2^16 in hundredths; also small values, near zero.
  std::uniform_int_distribution<std::int64_t> wide(-6553599, 6553599);
  std::uniform_int_distribution<std::int64_t> narrow(-20000, 20000);
  for (int trial = 0; trial < kTrials; ++trial) {
    float values[3];
    for (float& value : values) {
      const std::int64_t hundredths = (trial % 2 == 0) ? wide(random) : narrow(random);
      char text[32];
      std::snprintf(text, sizeof text, "%.2f", static_cast<double>(hundredths) / 100.0);
      value = std::strtof(text, nullptr);
    }
    const std::uint32_t seq = static_cast<std::uint32_t>(random());
    const std::string plain = FormatPlain(values[0], values[1], values[2]);
    const std::string framed = FormatFramed(seq, values[0], values[1], values[2]);
    ASSERT_FALSE(plain.empty());
    ASSERT_FALSE(framed.empty());
    const Parsed from_plain = Parse(WithoutTerminator(plain));
    const Parsed from_framed = Parse(WithoutTerminator(framed));
    ASSERT_EQ(from_plain.kind, MAGCAL_LINE_SAMPLE) << plain;
    ASSERT_EQ(from_framed.kind, MAGCAL_LINE_SAMPLE) << framed;
    EXPECT_EQ(from_framed.sample.seq, seq);
    const float plain_values[3] = {from_plain.sample.x, from_plain.sample.y,
                                   from_plain.sample.z};
    const float framed_values[3] = {from_framed.sample.x, from_framed.sample.y,
                                    from_framed.sample.z};
    for (int axis = 0; axis < 3; ++axis) {
      ASSERT_EQ(plain_values[axis], values[axis]) << plain;
      ASSERT_EQ(framed_values[axis], values[axis]) << framed;
    }
    EXPECT_EQ(FormatPlain(plain_values[0], plain_values[1], plain_values[2]), plain);
  }
}

// Arbitrary floats: the formatted value is within half a hundredth of the float, plus
// the one rounding of the float arithmetic: x * 100 rounds to half a float spacing of
// x * 100, which is at most one spacing of x in x's units: 0.005 + spacing(x).
TEST(ProtocolProperty, FormatIsWithinHalfAHundredth) {
  std::mt19937 random(kSeed + 1);
  std::uniform_real_distribution<float> value(-MAGCAL_PROTOCOL_MAX_VALUE,
                                              MAGCAL_PROTOCOL_MAX_VALUE);
  std::uniform_real_distribution<float> small(-3.0f, 3.0f);
  for (int trial = 0; trial < kTrials; ++trial) {
    const float x = (trial % 2 == 0) ? value(random) : small(random);
    const std::string line = FormatPlain(x, 0.0f, 0.0f);
    ASSERT_FALSE(line.empty());
    const double written = std::strtod(line.c_str(), nullptr);
    const double spacing = std::nextafter(std::fabs(x), INFINITY) - std::fabs(x);
    ASSERT_LE(std::fabs(written - x), 0.005 + spacing) << x << " -> " << line;
  }
}

// The parser agrees with strtof on numbers in exponent notation. Tolerance one float
// ulp: products with a positive power of ten round once in double, then again to float.
TEST(ProtocolProperty, ParseAgreesWithStrtof) {
  std::mt19937 random(kSeed + 2);
  std::uniform_real_distribution<double> mantissa(-9.999999, 9.999999);
  std::uniform_int_distribution<int> exponent(-12, 5);
  for (int trial = 0; trial < kTrials; ++trial) {
    char text[48];
    std::snprintf(text, sizeof text, "%.*e", trial % 9,
                  mantissa(random) * std::pow(10.0, exponent(random)));
    const std::string line = std::string(text) + ",0,0";
    const Parsed parsed = Parse(line);
    ASSERT_EQ(parsed.kind, MAGCAL_LINE_SAMPLE) << line;
    const float expected = std::strtof(text, nullptr);
    const float ulp = std::nextafter(std::fabs(expected), INFINITY) - std::fabs(expected);
    ASSERT_LE(std::fabs(parsed.sample.x - expected), ulp) << line;
  }
}

// Every proper prefix of a framed line is partial (or empty): a frame cut on the wire
// is never taken as data.
TEST(ProtocolProperty, EveryPrefixOfAFrameIsPartial) {
  std::mt19937 random(kSeed + 3);
  std::uniform_real_distribution<float> value(-500.0f, 500.0f);
  for (int trial = 0; trial < 500; ++trial) {
    const std::string line =
        WithoutTerminator(FormatFramed(static_cast<std::uint32_t>(random()),
                                       value(random), value(random), value(random)));
    EXPECT_EQ(Kind(""), MAGCAL_LINE_EMPTY);
    for (size_t n = 1; n < line.size(); ++n) {
      ASSERT_EQ(Kind(line.substr(0, n)), MAGCAL_LINE_PARTIAL) << line.substr(0, n);
    }
  }
}

// A plain line cut before its last value is partial; cut inside it, it still parses
// (the plain form cannot tell): the framed form exists for that.
TEST(ProtocolProperty, PlainPrefixesArePartialUntilTheLastValue) {
  const std::string line = "-12.34,5.60,-40.15";
  const size_t last = line.rfind(',') + 1;
  for (size_t n = 1; n < line.size(); ++n) {
    const magcal_line_kind kind = Kind(line.substr(0, n));
    if (n <= last || n == last + 1) {  // up to and including the lone '-' sign
      EXPECT_EQ(kind, MAGCAL_LINE_PARTIAL) << line.substr(0, n);
    } else {
      EXPECT_EQ(kind, MAGCAL_LINE_SAMPLE) << line.substr(0, n);
    }
  }
}

// XOR detects every single-byte change in the body; a change of the frame's structure
// never yields a sample different from the one sent.
TEST(ProtocolProperty, SingleByteCorruptionNeverYieldsAWrongSample) {
  std::mt19937 random(kSeed + 4);
  std::uniform_real_distribution<float> value(-500.0f, 500.0f);
  std::uniform_int_distribution<int> byte(1, 255);
  for (int trial = 0; trial < kTrials; ++trial) {
    const std::uint32_t seq = static_cast<std::uint32_t>(random());
    const std::string line =
        WithoutTerminator(FormatFramed(seq, value(random), value(random), value(random)));
    const Parsed original = Parse(line);
    ASSERT_EQ(original.kind, MAGCAL_LINE_SAMPLE);
    std::string corrupted = line;
    const size_t position = random() % line.size();
    do {
      corrupted[position] = static_cast<char>(byte(random));
    } while (corrupted[position] == line[position] || corrupted[position] == '\n');
    const Parsed parsed = Parse(corrupted);
    if (position > 0 && position < line.find('*')) {
      ASSERT_NE(parsed.kind, MAGCAL_LINE_SAMPLE) << corrupted;
    }
    if (parsed.kind == MAGCAL_LINE_SAMPLE) {
      ASSERT_EQ(parsed.sample.seq, original.sample.seq) << corrupted;
      ASSERT_EQ(parsed.sample.x, original.sample.x) << corrupted;
      ASSERT_EQ(parsed.sample.y, original.sample.y) << corrupted;
      ASSERT_EQ(parsed.sample.z, original.sample.z) << corrupted;
    }
  }
}

// Random bytes never crash the parser, and whatever it calls a sample is in range.
TEST(ProtocolProperty, RandomBytesGiveInRangeSamplesOnly) {
  std::mt19937 random(kSeed + 5);
  const std::string alphabet = "0123456789+-.,eE$*#MAG \r\tABCDEFnainf\x01\xff";
  for (int trial = 0; trial < kTrials; ++trial) {
    std::string line(random() % (MAGCAL_PROTOCOL_MAX_LINE + 10), ' ');
    for (char& c : line) c = alphabet[random() % alphabet.size()];
    const Parsed parsed = Parse(line);
    if (parsed.kind == MAGCAL_LINE_SAMPLE) {
      for (const float v : {parsed.sample.x, parsed.sample.y, parsed.sample.z}) {
        ASSERT_TRUE(std::isfinite(v)) << line;
        ASSERT_LE(std::fabs(v), MAGCAL_PROTOCOL_MAX_VALUE) << line;
      }
    }
  }
}

TEST(ProtocolChecksum, IsXorOfTheBytes) {
  EXPECT_EQ(magcal_protocol_checksum("", 0), 0);
  EXPECT_EQ(magcal_protocol_checksum("A", 1), 0x41);
  EXPECT_EQ(magcal_protocol_checksum("AB", 2), 0x41 ^ 0x42);
  // The NMEA 0183 example sentence, whose published checksum is 47.
  const std::string nmea =
      "GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,";
  EXPECT_EQ(magcal_protocol_checksum(nmea.data(), nmea.size()), 0x47);
}

TEST(ProtocolNames, AreDistinctAndNeverNull) {
  std::set<std::string> names;
  for (int kind = MAGCAL_LINE_SAMPLE; kind <= MAGCAL_LINE_INERTIAL; ++kind) {
    const char* name = magcal_line_kind_name(static_cast<magcal_line_kind>(kind));
    ASSERT_NE(name, nullptr);
    names.insert(name);
  }
  EXPECT_EQ(names.size(), static_cast<size_t>(MAGCAL_LINE_INERTIAL + 1));
  EXPECT_STREQ(magcal_line_kind_name(MAGCAL_LINE_CALIBRATION), "calibration");
  EXPECT_STREQ(magcal_line_kind_name(MAGCAL_LINE_BAD_CHECKSUM), "bad checksum");
  EXPECT_STREQ(magcal_line_kind_name(static_cast<magcal_line_kind>(99)), "unknown");
}

// ---- Protocol 2: the on-device calibration lines ------------------------------------

std::string FormatCalibration(const magcal_cal_line& line) {
  char buffer[MAGCAL_PROTOCOL_MAX_LINE + 3];
  const size_t n = magcal_protocol_format_calibration(buffer, sizeof buffer, &line);
  return std::string(buffer, n);
}

struct ParsedCalibration {
  magcal_line_kind kind;
  magcal_cal_line line;
};

ParsedCalibration ParseCalibration(const std::string& text) {
  std::unique_ptr<char[]> copy(new char[text.size() + 1]);
  std::memcpy(copy.get(), text.data(), text.size());
  ParsedCalibration parsed{};
  parsed.kind = magcal_protocol_parse_calibration(text.empty() ? nullptr : copy.get(),
                                                  text.size(), &parsed.line);
  return parsed;
}

magcal_cal_line Progress(std::uint32_t samples, std::uint32_t covered) {
  magcal_cal_line line{};
  line.type = MAGCAL_CAL_PROGRESS;
  line.samples = samples;
  line.cells_covered = covered;
  line.cells = 100;
  return line;
}

magcal_cal_line Result(magcal_cal_origin origin, magcal_cal_status status) {
  magcal_cal_line line = Progress(3000, 97);
  line.type = MAGCAL_CAL_RESULT;
  line.origin = origin;
  line.status = status;
  line.heading_error_deg = 0.0525f;
  return line;
}

magcal_cal_line Values(magcal_cal_type type, std::initializer_list<float> values) {
  magcal_cal_line line{};
  line.type = type;
  int i = 0;
  for (const float v : values) line.values[i++] = v;
  return line;
}

TEST(ProtocolCalibration, LinesAreWrittenAsDocumented) {
  EXPECT_EQ(FormatCalibration(Progress(1500, 83)), Frame("CALP,1500,83,100") + "\r\n");
  EXPECT_EQ(FormatCalibration(Result(MAGCAL_CAL_FROM_RUN, MAGCAL_CAL_OK)),
            Frame("CALR,run,ok,3000,97,100,0.053") + "\r\n");
  EXPECT_EQ(FormatCalibration(Result(MAGCAL_CAL_FROM_FLASH, MAGCAL_CAL_ILL_CONDITIONED)),
            Frame("CALR,stored,ill-conditioned,3000,97,100,0.053") + "\r\n");
  EXPECT_EQ(FormatCalibration(
                Values(MAGCAL_CAL_OFFSET, {-14.2737f, 0.3695f, -74.5737f, 46.0f})),
            Frame("CALB,-14.274,0.370,-74.574,46.000") + "\r\n");
  EXPECT_EQ(
      FormatCalibration(Values(MAGCAL_CAL_SOFT_IRON,
                               {1.0123456f, -0.0123456f, 0.0f, 0.98f, 0.001f, 1.02f})),
      Frame("CALW,1.012346,-0.012346,0.000000,0.980000,0.001000,1.020000") + "\r\n");
  for (int status = MAGCAL_CAL_OK; status <= MAGCAL_CAL_HEADING_ERROR_TOO_LARGE;
       ++status) {
    const std::string line = FormatCalibration(
        Result(MAGCAL_CAL_COMPILED_IN, static_cast<magcal_cal_status>(status)));
    EXPECT_NE(
        line.find(std::string(",") +
                  magcal_cal_status_name(static_cast<magcal_cal_status>(status)) + ","),
        std::string::npos)
        << line;
    EXPECT_LE(line.size(), MAGCAL_PROTOCOL_MAX_LINE + 2u);
  }
  EXPECT_STREQ(magcal_cal_origin_name(MAGCAL_CAL_COMPILED_IN), "compiled");
  EXPECT_STREQ(magcal_cal_status_name(static_cast<magcal_cal_status>(42)), "unknown");
}

TEST(ProtocolCalibration, FormatRefusesWhatItCannotWrite) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  EXPECT_EQ(FormatCalibration(Values(MAGCAL_CAL_OFFSET, {nan, 0, 0, 46})), "");
  EXPECT_EQ(FormatCalibration(Values(MAGCAL_CAL_OFFSET, {2e6f, 0, 0, 46})), "");
  // 6 decimals of W in 32 bits: |w| < 4294.97.
  EXPECT_EQ(FormatCalibration(Values(MAGCAL_CAL_SOFT_IRON, {5000.0f, 0, 0, 1, 0, 1})),
            "");
  magcal_cal_line line = Result(MAGCAL_CAL_FROM_RUN, MAGCAL_CAL_OK);
  line.status = static_cast<magcal_cal_status>(99);
  EXPECT_EQ(FormatCalibration(line), "");
  char tiny[10];
  const magcal_cal_line progress = Progress(1, 1);
  EXPECT_EQ(magcal_protocol_format_calibration(tiny, sizeof tiny, &progress), 0u);
}

TEST(ProtocolCalibration, ParsesBackWithinTheWrittenDecimals) {
  std::mt19937 random(kSeed + 6);
  std::uniform_real_distribution<float> offset(-500.0f, 500.0f), entry(-3.0f, 3.0f);
  for (int trial = 0; trial < 2000; ++trial) {
    const magcal_cal_line b =
        Values(MAGCAL_CAL_OFFSET, {offset(random), offset(random), offset(random),
                                   1.0f + std::fabs(offset(random))});
    const magcal_cal_line w =
        Values(MAGCAL_CAL_SOFT_IRON, {entry(random), entry(random), entry(random),
                                      entry(random), entry(random), entry(random)});
    for (const magcal_cal_line& sent : {b, w}) {
      const ParsedCalibration parsed =
          ParseCalibration(WithoutTerminator(FormatCalibration(sent)));
      ASSERT_EQ(parsed.kind, MAGCAL_LINE_CALIBRATION);
      ASSERT_EQ(parsed.line.type, sent.type);
      // Half a unit of the last decimal, plus the float rounding of the value scaled to
      // an integer (2^-24 relative) and of the parse.
      const double unit = sent.type == MAGCAL_CAL_OFFSET ? 1e-3 : 1e-6;
      for (int i = 0; i < (sent.type == MAGCAL_CAL_OFFSET ? 4 : 6); ++i) {
        EXPECT_NEAR(parsed.line.values[i], sent.values[i],
                    0.5 * unit + 2.0 * std::fabs(sent.values[i]) / (1 << 24));
      }
    }
  }
  const ParsedCalibration result = ParseCalibration(
      WithoutTerminator(FormatCalibration(Result(MAGCAL_CAL_FROM_FLASH, MAGCAL_CAL_OK))));
  ASSERT_EQ(result.kind, MAGCAL_LINE_CALIBRATION);
  EXPECT_EQ(result.line.type, MAGCAL_CAL_RESULT);
  EXPECT_EQ(result.line.origin, MAGCAL_CAL_FROM_FLASH);
  EXPECT_EQ(result.line.status, MAGCAL_CAL_OK);
  EXPECT_EQ(result.line.samples, 3000u);
  EXPECT_EQ(result.line.cells_covered, 97u);
  EXPECT_EQ(result.line.cells, 100u);
  EXPECT_FLOAT_EQ(result.line.heading_error_deg, 0.053f);
  // magcal_protocol_parse classifies without the details.
  EXPECT_EQ(Kind(Frame("CALP,10,1,100")), MAGCAL_LINE_CALIBRATION);
}

TEST(ProtocolCalibration, MalformedLinesHaveTheirKinds) {
  const struct {
    std::string line;
    magcal_line_kind kind;
  } cases[] = {
      {Frame("CALP,10,1"), MAGCAL_LINE_BAD_SYNTAX},                  // a field short
      {Frame("CALP,10,1,100,7"), MAGCAL_LINE_BAD_SYNTAX},            // a field over
      {Frame("CALQ,10,1,100"), MAGCAL_LINE_BAD_SYNTAX},              // no such line
      {Frame("CALR,flash,ok,1,1,100,0.1"), MAGCAL_LINE_BAD_SYNTAX},  // unknown origin
      {Frame("CALR,run,OK,1,1,100,0.1"), MAGCAL_LINE_BAD_SYNTAX},  // words are lower case
      {Frame("CALP,-1,1,100"), MAGCAL_LINE_BAD_SYNTAX},            // counts are unsigned
      {Frame("CALP,10,101,100"), MAGCAL_LINE_BAD_VALUE},  // more covered than cells
      {Frame("CALR,run,ok,1,1,100,-0.1"), MAGCAL_LINE_BAD_VALUE},
      {Frame("CALB,1,2,3,0"), MAGCAL_LINE_BAD_VALUE},  // field strength must be > 0
      {Frame("CALW,nan,0,0,1,0,1"), MAGCAL_LINE_BAD_VALUE},
      {Frame("CALB,1,2,3,4").substr(0, 12) + "X" + Frame("CALB,1,2,3,4").substr(13),
       MAGCAL_LINE_BAD_CHECKSUM},
      {"$CALB,1,2,3,4*00", MAGCAL_LINE_BAD_CHECKSUM},
  };
  for (const auto& c : cases) {
    EXPECT_EQ(ParseCalibration(c.line).kind, c.kind) << c.line;
    EXPECT_EQ(Kind(c.line), c.kind) << c.line;
  }
}

// `text` is a whole line of `kind`, and every proper prefix of it a partial line.
void ExpectEveryPrefixPartial(const std::string& text, magcal_line_kind kind) {
  ASSERT_EQ(Kind(text), kind) << text;
  for (size_t n = 1; n < text.size(); ++n) {
    EXPECT_EQ(Kind(text.substr(0, n)), MAGCAL_LINE_PARTIAL) << text.substr(0, n);
  }
}

TEST(ProtocolCalibration, EveryPrefixIsPartial) {
  for (const magcal_cal_line& line :
       {Progress(123456, 42),
        Result(MAGCAL_CAL_FROM_RUN, MAGCAL_CAL_HEADING_ERROR_TOO_LARGE),
        Values(MAGCAL_CAL_OFFSET, {-14.27f, 0.37f, -74.57f, 46.0f}),
        Values(MAGCAL_CAL_SOFT_IRON, {1.01f, -0.01f, 0.02f, 0.99f, 0.0f, 1.0f})}) {
    ExpectEveryPrefixPartial(WithoutTerminator(FormatCalibration(line)),
                             MAGCAL_LINE_CALIBRATION);
  }
}

TEST(ProtocolCalibration, Version1LinesParseAsBefore) {
  // What a protocol 1 device sends reads the same, and protocol 2 adds no sample form
  // (protocol 3's $IMU: ProtocolInertial below).
  EXPECT_GE(MAGCAL_PROTOCOL_VERSION, 2);
  EXPECT_EQ(Kind(Frame("MAG,17,-12.34,5.60,-40.15")), MAGCAL_LINE_SAMPLE);
  EXPECT_EQ(Kind("-12.34,5.60,-40.15"), MAGCAL_LINE_SAMPLE);
  EXPECT_EQ(Kind("# magcal firmware: protocol 1"), MAGCAL_LINE_MESSAGE);
  EXPECT_EQ(Kind(Frame("CAL,1,2,3")), MAGCAL_LINE_BAD_SYNTAX);
  EXPECT_EQ(Kind(Frame("MAGX,1,2,3,4")), MAGCAL_LINE_BAD_SYNTAX);
}

// ---- Protocol 3: the $IMU line (accelerometer and gyroscope)
// ---------------------------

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

std::string FormatInertial(const magcal_inertial& inertial) {
  char buffer[MAGCAL_PROTOCOL_MAX_INERTIAL_FORMATTED + 1];
  const size_t n = magcal_protocol_format_inertial(buffer, sizeof buffer, &inertial);
  return std::string(buffer, n);
}

struct ParsedInertial {
  magcal_line_kind kind;
  magcal_inertial inertial;
};

// From an exactly sized heap copy, so that ASan catches any read past the end.
ParsedInertial ParseInertial(const std::string& text) {
  std::unique_ptr<char[]> copy(new char[text.size() + 1]);
  std::memcpy(copy.get(), text.data(), text.size());
  ParsedInertial parsed{};
  parsed.inertial.seq = 7;
  parsed.kind = magcal_protocol_parse_inertial(text.empty() ? nullptr : copy.get(),
                                               text.size(), &parsed.inertial);
  return parsed;
}

TEST(ProtocolInertial, LineIsWrittenAsDocumented) {
  EXPECT_EQ(FormatInertial(
                Inertial(17, {0.1234f, -9.80665f, 0.0f}, {0.01234f, -0.00004f, 1.5f})),
            Frame("IMU,17,0.123,-9.807,0.000,0.0123,0.0000,1.5000") + "\r\n");
  // The longest line fits the declared maximum exactly.
  const std::string longest = FormatInertial(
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
    const std::string line = WithoutTerminator(FormatInertial(sent));
    const ParsedInertial parsed = ParseInertial(line);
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
    ASSERT_EQ(WithoutTerminator(FormatInertial(parsed.inertial)), line);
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
    EXPECT_EQ(ParseInertial(c.line).kind, c.kind) << c.line;
    EXPECT_EQ(Kind(c.line), c.kind) << c.line;
  }
  // Only an inertial line fills *out.
  const ParsedInertial magnetometer = ParseInertial(Frame("MAG,3,1,2,3"));
  EXPECT_EQ(magnetometer.kind, MAGCAL_LINE_SAMPLE);
  EXPECT_EQ(magnetometer.inertial.seq, 7u);
  // Blanks around the frame are allowed, as for $MAG; exponents too.
  const ParsedInertial spaced =
      ParseInertial("  " + Frame("IMU,5,1e-3,0,9.8,0,0,-2.5E-1") + " \r");
  ASSERT_EQ(spaced.kind, MAGCAL_LINE_INERTIAL);
  EXPECT_EQ(spaced.inertial.seq, 5u);
  EXPECT_FLOAT_EQ(spaced.inertial.accel[0], 0.001f);
  EXPECT_FLOAT_EQ(spaced.inertial.gyro[2], -0.25f);
}

TEST(ProtocolInertial, EveryPrefixIsPartial) {
  for (const magcal_inertial& inertial :
       {Inertial(123456, {-0.12f, 9.81f, -1.5f}, {0.0012f, -0.5f, 3.25f}),
        Inertial(4294967295u, {-1000.0f, 1000.0f, 0.0f}, {-100.0f, 100.0f, 0.0f})}) {
    ExpectEveryPrefixPartial(WithoutTerminator(FormatInertial(inertial)),
                             MAGCAL_LINE_INERTIAL);
  }
}

TEST(ProtocolInertial, EarlierVersionsLinesParseAsBefore) {
  // Protocol 3 adds $IMU; what a protocol 1 or 2 device sends reads the same.
  EXPECT_EQ(MAGCAL_PROTOCOL_VERSION, 3);
  const Parsed mag = Parse(Frame("MAG,17,-12.34,5.60,-40.15"));
  ASSERT_EQ(mag.kind, MAGCAL_LINE_SAMPLE);
  EXPECT_EQ(mag.sample.seq, 17u);
  EXPECT_FLOAT_EQ(mag.sample.z, -40.15f);
  EXPECT_EQ(Kind("-12.34,5.60,-40.15"), MAGCAL_LINE_SAMPLE);
  EXPECT_EQ(Kind(Frame("CALP,1500,83,100")), MAGCAL_LINE_CALIBRATION);
  EXPECT_EQ(Kind("# magcal firmware: protocol 2"), MAGCAL_LINE_MESSAGE);
  // An $IMU line is never taken for a magnetometer sample.
  EXPECT_EQ(Kind(Frame("IMU,1,1,2,3")), MAGCAL_LINE_BAD_SYNTAX);
}

TEST(ProtocolInertial, SingleByteCorruptionNeverYieldsAWrongLine) {
  const std::string line = WithoutTerminator(
      FormatInertial(Inertial(42, {0.25f, -9.75f, 1.125f}, {0.5f, -0.25f, 2.0f})));
  for (size_t i = 0; i < line.size(); ++i) {
    for (int byte = 1; byte < 256; ++byte) {
      if (static_cast<char>(byte) == line[i] || byte == '\n') continue;
      std::string corrupted = line;
      corrupted[i] = static_cast<char>(byte);
      const ParsedInertial parsed = ParseInertial(corrupted);
      if (parsed.kind != MAGCAL_LINE_INERTIAL) continue;
      // Only blanks before the '$' or after the checksum leave the line valid.
      EXPECT_EQ(WithoutTerminator(FormatInertial(parsed.inertial)), line) << corrupted;
    }
  }
}

}  // namespace
}  // namespace magcal
