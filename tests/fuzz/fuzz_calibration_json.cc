// Fuzzes the calibration JSON loader. Traps when it accepts a calibration that does not
// validate, or when an accepted calibration does not survive to_json -> from_json.
#include <cstddef>
#include <cstdint>
#include <string>

#include "magcal/json.h"

namespace {

void check(bool condition) {
  if (!condition) __builtin_trap();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  magcal::Calibration calibration;
  std::string error;
  if (!magcal::calibration_from_json(text, &calibration, &error)) {
    check(!error.empty());
    return 0;
  }
  std::string why;
  check(calibration.Validate(&why));
  magcal::Calibration again;
  check(magcal::calibration_from_json(magcal::to_json(calibration), &again, &error));
  check(again.offset == calibration.offset);
  check(again.soft_iron == calibration.soft_iron);
  check(again.field_strength == calibration.field_strength);
  check(again.raw_units == calibration.raw_units);
  check(again.field_units == calibration.field_units);
  check(again.alignment == calibration.alignment);
  check(again.dip.has_value() == calibration.dip.has_value());
  if (calibration.dip) {
    check(again.dip->degrees == calibration.dip->degrees);
    check(again.dip->source == calibration.dip->source);
  }
  // A file without alignment and dip is version 1, readable by an older magcal.
  const std::string v1 =
      std::string("{\n  \"format\": \"") + magcal::kCalibrationFormatV1;
  check((magcal::to_json(calibration).rfind(v1, 0) == 0) ==
        (!calibration.alignment && !calibration.dip));
  return 0;
}
