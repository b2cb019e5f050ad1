// What the binding files share: the objects behind the Python classes, the bind_*
// functions module.cc calls, and small helpers.
#ifndef MAGCAL_PYTHON_BINDINGS_H_
#define MAGCAL_PYTHON_BINDINGS_H_

#include <pybind11/pybind11.h>

#include <memory>
#include <optional>
#include <string>

#include "magcal/fit.h"
#include "magcal/read.h"
#include "magcal/samples.h"

namespace magcal_python {

namespace py = pybind11;

// Python magcal.Samples: samples read from a log, with the reader's report.
struct Recording {
  magcal::Samples samples;
  magcal::ReadReport report;
  std::string source;  // the path as given, or "<stream>"
};

// Python magcal.Fit: the summary, and the recording it was fitted to (null for an
// array), whose line numbers and read report the JSON lists as magcal_fit's does.
struct FitResult {
  magcal::FitSummary summary;
  std::shared_ptr<const Recording> input;
};

void bind_calibration(py::module_& m);
void bind_read(py::module_& m);
void bind_fit(py::module_& m);
void bind_simulate(py::module_& m);

// os.fspath(path) as a string: a str or any os.PathLike.
std::string path_string(py::handle path);
// magcal::save_calibration() (json.h) to os.fspath(path), the GIL released: written
// atomically, an existing file replaced only with `overwrite`. Raises FileExistsError
// when it exists without `overwrite`, OSError when it is a recording in progress or
// cannot be written, each with the library's message.
void save_calibration_file(py::handle path, const magcal::Calibration& calibration,
                           const magcal::FitSummary* summary,
                           const magcal::ReadReport* read_report,
                           const magcal::Samples* samples, bool overwrite);
// The C header of a fit's calibration, its comment stating the fit's figures; date_utc
// defaults to now. Raises ValueError when a value does not fit in a float.
std::string fit_c_header(const magcal::FitSummary& summary,
                         std::optional<std::string> date_utc);

}  // namespace magcal_python

#endif  // MAGCAL_PYTHON_BINDINGS_H_
