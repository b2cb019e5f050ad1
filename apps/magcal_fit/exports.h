// magcal_fit's outputs for other programs: --format c-header (firmware), --plot FILE.svg
// (the report people look at) and --apply CAL.json (calibrated CSV, streaming). Kept
// apart from main.cc so that it stays flags, library calls and exit codes.
#ifndef MAGCAL_APPS_MAGCAL_FIT_EXPORTS_H_
#define MAGCAL_APPS_MAGCAL_FIT_EXPORTS_H_

#include <string>

#include "magcal/samples.h"
#include "output.h"

namespace magcal_fit {

// --format c-header: the C header of magcal/export.h, dated now (UTC). A calibration that
// does not fit in floats gives a header with an #error line saying so, so that firmware
// built from it fails loudly instead of running with a wrong calibration.
std::string write_c_header(const FitResult& result);

// --plot: the SVG report of the fitted samples (plot.h). False, with the reason, when it
// cannot be drawn.
bool make_plot(const FitResult& result, std::string* svg, std::string* error);

// --apply CAL.json INPUT: writes the calibrated samples of INPUT as CSV on stdout, line
// by line. Returns magcal_fit's exit code: 0 done, 1 unreadable calibration or input
// (stderr says which line or field and why).
int run_apply(const std::string& calibration_path, const std::string& input,
              const magcal::ReadOptions& read_options);

}  // namespace magcal_fit

#endif  // MAGCAL_APPS_MAGCAL_FIT_EXPORTS_H_
