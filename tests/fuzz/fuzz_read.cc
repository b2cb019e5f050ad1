// Fuzzes the sample reader: format, header and column detection, limits, subsampling.
//
// Input: the first byte picks the options, the rest is the file.
//   bit 0  strict            bit 1  max_line_bytes = 64    bit 2  max_columns = 8
//   bit 3  max_samples = 10  bits 4-5  columns: detect / "2,3,4" / "mx,my,mz" / "1,2,3"
//   bits 6-7  max_samples: 1 = 100 (the coverage grid), 2 = ReadOptions::kMaxSamplesLimit
//             (must not allocate for it); 0 and 3 leave bit 3's choice (so the older
//             seeds, 0xff among them, mean what they did)
// Traps when an invariant of ReadReport and Samples breaks (read.h, samples.h).
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <sstream>
#include <string>

#include "magcal/json.h"
#include "magcal/read.h"

namespace {

void check(bool condition) {
  if (!condition) __builtin_trap();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const std::uint8_t flags = data[0];
  magcal::ReadOptions options;
  options.strict = (flags & 1) != 0;
  if (flags & 2) options.max_line_bytes = 64;
  if (flags & 4) options.max_columns = 8;
  if (flags & 8) options.max_samples = 10;
  if (((flags >> 6) & 3) == 1) options.max_samples = 100;
  if (((flags >> 6) & 3) == 2)
    options.max_samples = magcal::ReadOptions::kMaxSamplesLimit;
  switch ((flags >> 4) & 3) {
    case 1:
      options.columns = {"2", "3", "4"};
      break;
    case 2:
      options.columns = {"mx", "my", "mz"};
      break;
    case 3:
      options.columns = {"1", "2", "3"};
      break;
    default:
      break;
  }
  std::istringstream input(
      std::string(reinterpret_cast<const char*>(data + 1), size - 1));
  magcal::Samples samples;
  const magcal::ReadReport report = magcal::read_samples(input, options, &samples);

  check(report.lines_total >= 0 && report.lines_skipped <= report.lines_total);
  check(static_cast<int>(report.errors.size()) <= options.max_reported_errors ||
        options.strict);
  if (report.ok()) {
    check(samples.size() > 0);
    check(samples.size() == report.samples_kept);
    check(report.samples_kept <= report.samples_read);
    check(options.max_samples == 0 || samples.size() <= options.max_samples);
    check(report.subsampled == (report.samples_kept < report.samples_read));
    check(samples.raw.allFinite());
    check(samples.raw.cwiseAbs().maxCoeff() <= options.max_abs_value);
    check(static_cast<std::int64_t>(samples.line_numbers.size()) == samples.size());
    for (std::size_t i = 0; i < samples.line_numbers.size(); ++i) {
      check(samples.line_numbers[i] >= 1 &&
            samples.line_numbers[i] <= report.lines_total);
      check(i == 0 || samples.line_numbers[i - 1] < samples.line_numbers[i]);
    }
    check(samples.time_s.empty() ||
          static_cast<std::int64_t>(samples.time_s.size()) == samples.size());
  } else {
    check(samples.size() == 0);
    check(!report.message.empty());
  }
  // The report goes into JSON whatever bytes the header held.
  const std::string json = magcal::to_json(magcal::Calibration(), nullptr, &report);
  check(!json.empty());
  check(!report.BriefReport().empty());
  return 0;
}
