// Comparing two calibrations of one magnetometer: how far apart are the headings they
// give? For example the library's fit of a recording and the on-device fit of the same
// samples (magcal_log --device-fit).
#ifndef MAGCAL_COMPARE_H_
#define MAGCAL_COMPARE_H_

#include "magcal/calibration.h"

namespace magcal {

// RMS angle, in degrees, between the field directions that `reference` and `other` give
// for the same raw samples, over field directions uniform on the sphere as `reference`
// calibrates them: for each of 2000 near-uniform unit directions u, the raw sample
// m = b + F W^-1 u that `reference` maps to the field along u, and the angle between u
// and other.apply(m). Independent of either field strength (a scale does not turn a
// direction). The full 3-D angle: a compass heading, its horizontal part, differs by no
// more. Precondition: both calibrations Validate().
double heading_difference_deg(const Calibration& reference, const Calibration& other);

}  // namespace magcal

#endif  // MAGCAL_COMPARE_H_
