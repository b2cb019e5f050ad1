// Calibrations written for other programs: a C header of floats for firmware.
//
// The header defines exactly these macros, in calibrated = R W (raw - b) form (the model
// in calibration.h), as brace initialisers of plain C floats:
//   MAGCAL_CAL_OFFSET          {bx, by, bz}                 b, raw units, subtracted
//   MAGCAL_CAL_SOFT_IRON       {{w00,w01,w02},{w10,...},...} W, row-major
//   MAGCAL_CAL_ALIGNMENT       {{r00,r01,r02},{r10,...},...} R, row-major, applied after
//   W;
//                                                           the identity when the
//                                                           calibration has no alignment
//   MAGCAL_CAL_FIELD_STRENGTH  f                            |h|, calibrated units
// MAGCAL_CAL_ALIGNMENT is always defined, so that code written once applies R W (raw - b)
// whether or not a fit estimated R; headers written before it existed lack it (firmware/
// takes R = I then).
// e.g.  static const float offset[3] = MAGCAL_CAL_OFFSET;
// It is guarded by MAGCAL_CALIBRATION_DATA_H_ and carries a comment with the fit's date,
// sample count, model, predicted heading error and units. Each number is the float
// nearest to the double, printed with 9 significant digits (%.9g), so that a C compiler
// reads back exactly that float.
#ifndef MAGCAL_EXPORT_H_
#define MAGCAL_EXPORT_H_

#include <cstdint>
#include <string>

#include "magcal/calibration.h"
#include "magcal/fit.h"

namespace magcal {

// What the header's comment says about the fit. Fields left empty or negative are
// written as "unknown".
struct ExportInfo {
  std::string date_utc;                       // e.g. "2026-12-13T01:02:03Z"
  std::int64_t samples = -1;                  // samples used by the fit
  std::string model;                          // e.g. "symmetric"
  double predicted_heading_error_deg = -1.0;  // predicted RMS heading error, degrees
};

// The info of a fit: samples, model and predicted heading error from `summary` (unknown
// when the summary's is not positive, i.e. was not computed), and `date_utc` as given
// (see utc_now_iso8601()).
ExportInfo export_info(const FitSummary& summary, const std::string& date_utc);

// The current time, UTC, as "YYYY-MM-DDTHH:MM:SSZ".
std::string utc_now_iso8601();

// Writes the C header for `calibration` into *header. Returns false, with the reason in
// *error and *header untouched, when the calibration fails Calibration::Validate() or a
// value does not fit in a float.
bool to_c_header(const Calibration& calibration, const ExportInfo& info,
                 std::string* header, std::string* error);

}  // namespace magcal

#endif  // MAGCAL_EXPORT_H_
