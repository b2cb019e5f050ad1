// libFuzzer target for the serial line protocol (include/magcal/protocol.h).
//
// Feeds the input to the parser whole and split into lines at '\n' (as magcal_log
// splits them), from an exactly sized heap copy so that ASan sees any read past the
// end. Checks that every sample is finite and in range, and that formatting a sample
// and parsing the text back is stable: the same kind, the same sequence number, and for
// |value| < 65536 (where two decimals round-trip through a float, protocol.h) the same
// text when formatted again. A calibration line (protocol 2) must read back the same from
// magcal_protocol_parse_calibration(), hold finite in-range values, and format to a line
// that parses again to the same type. An inertial line (protocol 3) must read back the
// same from magcal_protocol_parse_inertial(), hold finite values within its limits, and
// format to a line that parses to the same seq and, formatted again, the same text.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <memory>

#include "magcal/protocol.h"

namespace {

void check(bool condition) {
  if (!condition) std::abort();
}

void check_line(const char* data, std::size_t size) {
  std::unique_ptr<char[]> copy(new char[size == 0 ? 1 : size]);
  if (size > 0) std::memcpy(copy.get(), data, size);
  magcal_sample sample{};
  const magcal_line_kind kind = magcal_protocol_parse(copy.get(), size, &sample);
  check(magcal_line_kind_name(kind) != nullptr);
  magcal_cal_line calibration{};
  check(magcal_protocol_parse_calibration(copy.get(), size, &calibration) == kind);
  if (kind == MAGCAL_LINE_CALIBRATION) {
    check(calibration.cells_covered <= calibration.cells);
    check(std::isfinite(calibration.heading_error_deg) &&
          calibration.heading_error_deg >= 0.0f);
    for (const float value : calibration.values) {
      check(std::isfinite(value) && std::fabs(value) <= MAGCAL_PROTOCOL_MAX_VALUE);
    }
    char text[MAGCAL_PROTOCOL_MAX_LINE + 3];
    const std::size_t n =
        magcal_protocol_format_calibration(text, sizeof text, &calibration);
    // W beyond +-4294 cannot be written at 6 decimals: then the formatter says so.
    if (n > 2) {
      magcal_cal_line again{};
      check(magcal_protocol_parse_calibration(text, n - 2, &again) ==
            MAGCAL_LINE_CALIBRATION);
      check(again.type == calibration.type);
    }
    return;
  }
  magcal_inertial inertial{};
  check(magcal_protocol_parse_inertial(copy.get(), size, &inertial) == kind);
  if (kind == MAGCAL_LINE_INERTIAL) {
    for (int i = 0; i < 3; ++i) {
      check(std::isfinite(inertial.accel[i]) &&
            std::fabs(inertial.accel[i]) <= MAGCAL_PROTOCOL_MAX_ACCEL);
      check(std::isfinite(inertial.gyro[i]) &&
            std::fabs(inertial.gyro[i]) <= MAGCAL_PROTOCOL_MAX_GYRO);
    }
    char text[MAGCAL_PROTOCOL_MAX_INERTIAL_FORMATTED + 1];
    const std::size_t n = magcal_protocol_format_inertial(text, sizeof text, &inertial);
    check(n > 2 && n <= MAGCAL_PROTOCOL_MAX_INERTIAL_FORMATTED);
    magcal_inertial again{};
    check(magcal_protocol_parse_inertial(text, n - 2, &again) == MAGCAL_LINE_INERTIAL);
    check(again.seq == inertial.seq);
    char twice[MAGCAL_PROTOCOL_MAX_INERTIAL_FORMATTED + 1];
    check(magcal_protocol_format_inertial(twice, sizeof twice, &again) == n &&
          std::memcmp(text, twice, n) == 0);
    return;
  }
  if (kind != MAGCAL_LINE_SAMPLE) return;
  const float values[3] = {sample.x, sample.y, sample.z};
  for (const float value : values) {
    check(std::isfinite(value));
    check(std::fabs(value) <= MAGCAL_PROTOCOL_MAX_VALUE);
  }
  char line[MAGCAL_PROTOCOL_MAX_FORMATTED + 1];
  const std::size_t n = magcal_protocol_format_framed(line, sizeof line, sample.seq,
                                                      sample.x, sample.y, sample.z);
  check(n > 2 && n <= MAGCAL_PROTOCOL_MAX_FORMATTED);
  magcal_sample again{};
  check(magcal_protocol_parse(line, n - 2, &again) == MAGCAL_LINE_SAMPLE);
  check(again.seq == sample.seq && again.has_seq == 1);
  if (std::fabs(sample.x) < 65536.0f && std::fabs(sample.y) < 65536.0f &&
      std::fabs(sample.z) < 65536.0f) {
    char twice[MAGCAL_PROTOCOL_MAX_FORMATTED + 1];
    const std::size_t m = magcal_protocol_format_framed(twice, sizeof twice, again.seq,
                                                        again.x, again.y, again.z);
    check(m == n && std::memcmp(line, twice, n) == 0);
  }
  char plain[MAGCAL_PROTOCOL_MAX_FORMATTED + 1];
  const std::size_t p =
      magcal_protocol_format_plain(plain, sizeof plain, sample.x, sample.y, sample.z);
  check(p > 2 && magcal_protocol_parse(plain, p - 2, nullptr) == MAGCAL_LINE_SAMPLE);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const char* bytes = reinterpret_cast<const char*>(data);
  check_line(bytes, size);
  std::size_t begin = 0;
  for (std::size_t i = 0; i < size; ++i) {
    if (bytes[i] == '\n') {
      check_line(bytes + begin, i - begin);
      begin = i + 1;
    }
  }
  if (begin < size) check_line(bytes + begin, size - begin);
  return 0;
}
