#include "magcal/compare.h"

#include "uncertainty.h"

namespace magcal {

double heading_difference_deg(const Calibration& reference, const Calibration& other) {
  // The accuracy suites' measure of an estimate against the truth (docs/bound.md).
  return internal::direction_error_deg(reference, other);
}

}  // namespace magcal
