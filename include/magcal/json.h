// Calibration and fit summary as JSON, and files of it (load_calibration(),
// save_calibration()). The format is versioned by a "format" key ("magcal-calibration/1"
// or "/2") and documented in docs/json_format.md. nlohmann-json stays inside src/.
#ifndef MAGCAL_JSON_H_
#define MAGCAL_JSON_H_

#include <string>

#include "magcal/calibration.h"
#include "magcal/fit.h"
#include "magcal/read.h"

namespace magcal {

// The format versions. Version 2 adds the optional "alignment" (R) and "dip_deg" /
// "dip_source". to_json() writes version 1 when the calibration has neither, so that a
// file without them stays readable by a magcal that knows only version 1, and version 2
// otherwise; the loader reads both.
inline constexpr const char* kCalibrationFormatV1 = "magcal-calibration/1";
inline constexpr const char* kCalibrationFormatV2 = "magcal-calibration/2";
// The version to_json() writes for `calibration`.
inline const char* calibration_format(const Calibration& calibration) {
  return calibration.alignment || calibration.dip ? kCalibrationFormatV2
                                                  : kCalibrationFormatV1;
}

// Calibration alone, plus the summary and read-report fields when given (nullable).
// With the samples the summary was fitted to, "fit" also lists the input lines of the
// outliers and saturated readings ("outlier_lines", "saturated_lines", mapped through
// samples->line_numbers); the loader ignores them.
std::string to_json(const Calibration& calibration, const FitSummary* summary = nullptr,
                    const ReadReport* read_report = nullptr,
                    const Samples* samples = nullptr);

// Parses and validates a calibration: format version (1 or 2), finite numbers, symmetric
// positive-definite soft_iron, positive field_strength, and in version 2 the alignment
// (a rotation) and the dip. On failure returns false with
// a reason naming the field in *error.
bool calibration_from_json(const std::string& text, Calibration* calibration,
                           std::string* error);
bool load_calibration(const std::string& path, Calibration* calibration,
                      std::string* error);

// What save_calibration() did.
enum class SaveStatus {
  kSaved,       // `path` holds the calibration
  kExists,      // `path` exists (a dangling symlink too) and overwrite was false
  kInProgress,  // `path` is a recording in progress (a file another program is writing
                // under an flock(), as magcal_log writes its CSV): never replaced
  kFailed,      // it could not be written: a missing folder, no permission, a full disk
};

// Writes to_json(calibration, summary, read_report, samples) to `path` the way magcal's
// tools write their outputs: to a temporary file beside it ("PATH.tmp.<pid>"), synced,
// then renamed onto it, so that a reader never sees half a file and on any failure
// `path` is left as it was. An existing `path` is replaced only when `overwrite`, and a
// recording in progress never. On anything but kSaved, *error (may be null) says why,
// naming the path.
SaveStatus save_calibration(const std::string& path, const Calibration& calibration,
                            bool overwrite, std::string* error);
SaveStatus save_calibration(const std::string& path, const Calibration& calibration,
                            const FitSummary* summary, const ReadReport* read_report,
                            const Samples* samples, bool overwrite, std::string* error);

}  // namespace magcal

#endif  // MAGCAL_JSON_H_
