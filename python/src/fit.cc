// magcal.fit() and magcal.Fit: fit.h's fit() with FitOptions as keyword arguments, and
// FitSummary with the JSON of magcal_fit --format json.
#include "magcal/fit.h"

#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "arrays.h"
#include "bindings.h"
#include "magcal/coverage.h"
#include "magcal/json.h"
#include "magcal/solver_logging.h"

namespace magcal_python {
namespace {

using magcal::FitOptions;
using magcal::FitStatus;
using magcal::FitSummary;

constexpr const char* kFitDoc =
    R"(Fits a hard/soft-iron calibration h = W (m - b) to raw magnetometer samples.

The pipeline and defaults of magcal_fit: an algebraic ellipsoid fit, then the
maximum-likelihood refinement (Ceres), the parameter covariance, the predicted heading
error and the coverage. The GIL is released while it runs.

samples            an (N, 3) array of raw samples, one per row, of any real dtype and
                   memory order (a (3, N) array is refused), or the Samples of
                   magcal.read(), which also gives the units and the input lines
model              sphere, diagonal, symmetric (default) or auto
loss               none, huber (default) or cauchy
field              local field strength, e.g. 48.5; default: keep the input's units
                   (det W = 1, field_strength is the fitted radius)
field_units        units of field, e.g. "uT"; they become Calibration.field_units
raw_units          units of an array's samples (Samples carry their own)
max_heading_error  refuse when the predicted RMS heading error over the attitudes of
                   use exceeds this, degrees
loss_scale         robust loss scale in raw units; <= 0: 2 x the robust noise sigma
min_coverage       also refuse below this fraction of the sphere's coverage cells
                   (default 0: the predicted heading error decides)
weighting          balanced (default: each region of field directions counts about
                   equally, however long the device stayed there) or time
inclination        the field's inclination (dip) here, degrees; default: from the
                   accelerometer of a Samples that has one, else 60
use_accel          use a Samples' accelerometer and gyroscope columns (default True):
                   they tell the attitudes of use and the inclination
use_gyro           use a Samples' gyroscope (and time column) for the gyroscope-aided
                   fit (default True; magcal_fit --no-gyro: False)
gyro_pair_seconds  seconds between the two samples of a pair of the gyroscope-aided fit
max_gyro_shift     keep the gyroscope-aided calibration only when it turns the field
                   directions by at most this many of the magnitude-only fit's
                   predicted direction errors
min_samples        fewest samples accepted
max_iterations     iteration cap of the refinement
min_reciprocal_condition
                   refuse a model whose scaled information matrix is worse conditioned
refine             False: return the algebraic fit alone (for comparison)
verbose            put the optimiser's full report in Fit.solver_report

Returns a Fit. When the data cannot support a calibration the Fit has ok == False,
a status and the message magcal_fit prints; "sample i" in a message is row i. A bad
argument raises ValueError naming it.)";

constexpr const char* kFitClassDoc =
    R"(The result of magcal.fit(): a calibration, or why there is none.

ok, status and message say whether the calibration may be used; calibration is None
when it may not. The figures are FitSummary's (magcal/fit.h): RMS before and after,
noise, outliers, covariance, predicted heading error, coverage. to_json() and save()
write what magcal_fit --format json and -o write.)";

constexpr const char* kCovarianceParameters[9] = {"b_x",  "b_y",  "b_z",  "W_xx", "W_xy",
                                                  "W_xz", "W_yy", "W_yz", "W_zz"};

// FitOptions::Validate names the C++ field ("max_heading_error_deg must be ..."): the
// caller typed the keyword, so name that instead.
std::string name_the_keyword(const std::string& why) {
  static const std::pair<const char*, const char*> kKeywords[] = {
      {"max_heading_error_deg", "max_heading_error"},
      {"field_strength", "field"},
      {"inclination_deg", "inclination"},
      {"gyroscope.pair_seconds", "gyro_pair_seconds"},
      {"gyroscope.max_shift_ratio", "max_gyro_shift"},
  };
  for (const auto& [field, keyword] : kKeywords) {
    const std::string name = field;
    if (why.compare(0, name.size(), name) == 0) return keyword + why.substr(name.size());
  }
  return why;
}

struct FitArguments {
  FitOptions options;
  std::string field_units;
  std::optional<std::string> raw_units;
};

std::shared_ptr<FitResult> run_fit(py::handle samples, const FitArguments& arguments) {
  auto result = std::make_shared<FitResult>();
  std::string units;
  if (py::isinstance<Recording>(samples)) {
    result->input = samples.cast<std::shared_ptr<Recording>>();
    units = result->input->samples.units;
    const magcal::Samples& recorded = result->input->samples;
    py::gil_scoped_release release;
    const magcal::ScopedQuietSolverLogging quiet;  // no glog lines from Ceres
    result->summary = magcal::fit(recorded, arguments.options);
  } else {
    const RawSamples raw(samples, "samples");
    const RawView view = raw.view();
    py::gil_scoped_release release;
    const magcal::ScopedQuietSolverLogging quiet;
    result->summary = magcal::fit(view, arguments.options);
  }
  if (arguments.raw_units) units = *arguments.raw_units;
  FitSummary& summary = result->summary;
  if (summary.status == FitStatus::kInvalidOptions) {
    throw py::value_error(name_the_keyword(summary.message));
  }
  // As magcal_fit: the calibration carries the input's units, and --field's when given.
  summary.calibration.raw_units = units;
  summary.calibration.field_units =
      arguments.options.field_strength ? arguments.field_units : units;
  return result;
}

std::shared_ptr<FitResult> fit(
    const py::object& samples, const std::string& model, const std::string& loss,
    std::optional<double> field, std::string field_units,
    std::optional<std::string> raw_units, double max_heading_error, double loss_scale,
    double min_coverage, std::int64_t min_samples, int max_iterations,
    double min_reciprocal_condition, bool refine, bool verbose,
    const std::string& weighting, std::optional<double> inclination, bool use_accel,
    bool use_gyro, double gyro_pair_seconds, double max_gyro_shift) {
  FitArguments arguments;
  FitOptions& options = arguments.options;
  if (!magcal::parse_model(model, &options.model)) {
    throw py::value_error("model: unknown model '" + model +
                          "' (sphere, diagonal, symmetric or auto)");
  }
  if (!magcal::parse_loss(loss, &options.loss)) {
    throw py::value_error("loss: unknown loss '" + loss + "' (none, huber or cauchy)");
  }
  options.field_strength = field;
  options.max_heading_error_deg = max_heading_error;
  options.loss_scale = loss_scale;
  options.min_coverage = min_coverage;
  options.min_samples = min_samples;
  options.max_iterations = max_iterations;
  options.min_reciprocal_condition = min_reciprocal_condition;
  options.refine = refine;
  options.verbose = verbose;
  if (!magcal::parse_weighting(weighting, &options.weighting)) {
    throw py::value_error("weighting: unknown weighting '" + weighting +
                          "' (balanced or time)");
  }
  options.inclination_deg = inclination;
  options.accelerometer.use = use_accel;
  options.gyroscope.use = use_gyro;
  options.gyroscope.pair_seconds = gyro_pair_seconds;
  options.gyroscope.max_shift_ratio = max_gyro_shift;
  std::string why;
  if (!options.Validate(&why)) throw py::value_error(name_the_keyword(why));
  if (!field && !field_units.empty()) {
    throw py::value_error("field_units: given without field");
  }
  arguments.field_units = std::move(field_units);
  arguments.raw_units = std::move(raw_units);
  return run_fit(samples, arguments);
}

const FitSummary& ok_summary(const FitResult& r) {
  if (!r.summary.ok()) {
    throw py::value_error("no calibration: the fit was refused (" +
                          std::string(magcal::to_string(r.summary.status)) +
                          "): " + r.summary.message);
  }
  return r.summary;
}

std::string to_json(const FitResult& r) {
  const FitSummary& summary = ok_summary(r);
  if (r.input == nullptr) return magcal::to_json(summary.calibration, &summary);
  return magcal::to_json(summary.calibration, &summary, &r.input->report,
                         &r.input->samples);
}

py::array indices(const std::vector<std::int64_t>& v) {
  return py::array_t<std::int64_t>(static_cast<py::ssize_t>(v.size()), v.data());
}

void bind_coverage(py::module_& m) {
  using magcal::Coverage;
  py::class_<Coverage>(m, "Coverage",
                       "How well the samples cover the sphere of field directions "
                       "(magcal/coverage.h).")
      .def_readonly("fraction", &Coverage::fraction,
                    "fraction of equal-area cells holding calibrated directions, 0..1")
      .def_readonly("cells", &Coverage::cells)
      .def_readonly("cells_covered", &Coverage::cells_covered)
      .def_property_readonly(
          "counts",
          [](const Coverage& c) {
            return py::array_t<int>(static_cast<py::ssize_t>(c.counts.size()),
                                    c.counts.data());
          },
          "samples per cell, numbered as coverage_cell() numbers them")
      .def_readonly("spread", &Coverage::spread,
                    "spread along each principal sensor direction, weakest first (1: a "
                    "uniformly covered sphere, 0: none)")
      .def_readonly("spread_directions", &Coverage::spread_directions,
                    "the principal directions, as columns")
      .def_property_readonly(
          "weak_axes",
          [](const Coverage& c) {
            Eigen::Matrix3Xd axes(3, static_cast<Eigen::Index>(c.weak_axes.size()));
            for (std::size_t i = 0; i < c.weak_axes.size(); ++i) {
              axes.col(static_cast<Eigen::Index>(i)) = c.weak_axes[i];
            }
            return rows_of(axes);
          },
          "(K, 3): rotation axes the data does not turn the sensor about enough")
      .def_readonly("hints", &Coverage::hints,
                    "one hint per weak axis, e.g. 'rotate about the X axis'")
      .def("__repr__", [](const Coverage& c) {
        return py::str("<Coverage {:.0f} % of {} cells{}>")
            .format(100.0 * c.fraction, c.cells,
                    c.hints.empty() ? std::string() : ": " + c.hints.front());
      });
}

void bind_status(py::module_& m) {
  py::enum_<FitStatus>(m, "FitStatus", "Fit.status; str() gives magcal_fit's wording.")
      .value("OK", FitStatus::kOk)
      .value("INVALID_OPTIONS", FitStatus::kInvalidOptions)
      .value("TOO_FEW_SAMPLES", FitStatus::kTooFewSamples)
      .value("DEGENERATE", FitStatus::kDegenerate)
      .value("NOT_ELLIPSOID", FitStatus::kNotEllipsoid)
      .value("NO_CONVERGENCE", FitStatus::kNoConvergence)
      .value("ILL_CONDITIONED", FitStatus::kIllConditioned)
      .value("HEADING_ERROR_TOO_LARGE", FitStatus::kHeadingErrorTooLarge)
      .def(
          "__str__", [](FitStatus s) { return magcal::to_string(s); }, py::prepend());
}

#define MAGCAL_SUMMARY_FIELD(name, doc) \
  def_property_readonly(                \
      #name, [](const FitResult& r) { return r.summary.name; }, doc)

void bind_fit_class(py::module_& m) {
  py::class_<FitResult, std::shared_ptr<FitResult>>(m, "Fit", kFitClassDoc)
      .def_property_readonly(
          "ok", [](const FitResult& r) { return r.summary.ok(); },
          "True when the calibration may be used")
      .MAGCAL_SUMMARY_FIELD(status, "a FitStatus; str(status) is magcal_fit's wording")
      .MAGCAL_SUMMARY_FIELD(message, "one or two sentences a user can act on")
      .def_property_readonly(
          "calibration",
          [](const FitResult& r) -> py::object {
            if (!r.summary.ok()) return py::none();
            return py::cast(r.summary.calibration);
          },
          "the Calibration, or None when the fit was refused")
      .def_property_readonly(
          "model", [](const FitResult& r) { return magcal::to_string(r.summary.model); },
          "the model used: sphere, diagonal or symmetric")
      .MAGCAL_SUMMARY_FIELD(model_reason, "why that model (auto: the BIC comparison)")
      .MAGCAL_SUMMARY_FIELD(samples_used, "samples fitted")
      .MAGCAL_SUMMARY_FIELD(rms_before, "RMS of |m| - mean |m|, raw units")
      .MAGCAL_SUMMARY_FIELD(rms_before_percent, "the same, % of the mean")
      .MAGCAL_SUMMARY_FIELD(rms_after, "RMS of |h| - field_strength, calibrated units")
      .MAGCAL_SUMMARY_FIELD(rms_after_percent, "the same, % of the field")
      .MAGCAL_SUMMARY_FIELD(noise_sigma, "noise sigma from the residuals, raw units")
      .MAGCAL_SUMMARY_FIELD(loss_scale, "the robust loss scale used, raw units")
      .def_property_readonly(
          "outliers",
          [](const FitResult& r) { return indices(r.summary.outlier_indices); },
          "(K,) int64: rows farther than 4 noise sigmas from the ellipsoid")
      .def_property_readonly(
          "saturated",
          [](const FitResult& r) { return indices(r.summary.saturated_indices); },
          "(K,) int64: rows clipped at the sensor's range, left out of the fit")
      .MAGCAL_SUMMARY_FIELD(saturation, "e.g. 'x at 4912 (945 samples)'")
      .MAGCAL_SUMMARY_FIELD(iterations, "refinement iterations")
      .MAGCAL_SUMMARY_FIELD(termination, "e.g. 'CONVERGENCE'")
      .MAGCAL_SUMMARY_FIELD(solver_report, "Ceres' brief (verbose: full) report")
      .MAGCAL_SUMMARY_FIELD(covariance,
                            "(9, 9) covariance of b_x, b_y, b_z, W_xx, W_xy, W_xz, W_yy, "
                            "W_yz, W_zz (covariance_parameters)")
      .def_property_readonly_static(
          "covariance_parameters",
          [](py::object) {
            return py::tuple(py::cast(std::vector<std::string>(
                std::begin(kCovarianceParameters), std::end(kCovarianceParameters))));
          },
          "names of the covariance's rows and columns")
      .MAGCAL_SUMMARY_FIELD(predicted_heading_error_deg,
                            "predicted RMS heading error over the attitudes of use "
                            "(heading_envelope), deg: the verdict's figure")
      .def_property_readonly(
          "heading_envelope",
          [](const FitResult& r) {
            return magcal::to_string(r.summary.heading_envelope);
          },
          "which attitudes predicted_heading_error_deg is over")
      .MAGCAL_SUMMARY_FIELD(predicted_heading_error_visited_deg,
                            "the same over the field directions the log visited, deg")
      .MAGCAL_SUMMARY_FIELD(predicted_heading_error_sphere_deg,
                            "the same over the whole sphere, deg")
      .MAGCAL_SUMMARY_FIELD(predicted_heading_error_noise_deg,
                            "the part white sensor noise alone explains, deg")
      .MAGCAL_SUMMARY_FIELD(predicted_direction_error_deg,
                            "predicted RMS 3-D field-direction error, whole sphere, deg")
      .MAGCAL_SUMMARY_FIELD(inclination_deg, "the inclination the heading figures use")
      .def_property_readonly(
          "inclination_source",
          [](const FitResult& r) {
            return magcal::to_string(r.summary.inclination_source);
          },
          "given, accelerometer, sweep or assumed")
      .MAGCAL_SUMMARY_FIELD(static_samples, "static accelerometer samples used")
      .def_property_readonly(
          "weighting",
          [](const FitResult& r) { return magcal::to_string(r.summary.weighting); },
          "balanced or time")
      .MAGCAL_SUMMARY_FIELD(effective_samples, "(sum w)^2 / sum w^2 of the fit's weights")
      .MAGCAL_SUMMARY_FIELD(white_noise_sigma,
                            "white noise sigma from the residual's second differences")
      .MAGCAL_SUMMARY_FIELD(structured_residual,
                            "RMS of the residual beyond white noise, raw units")
      .MAGCAL_SUMMARY_FIELD(time_correlated_structure,
                            "the residual has structure correlated in time")
      .MAGCAL_SUMMARY_FIELD(repeatable_structure,
                            "the residual has structure repeatable over directions")
      .MAGCAL_SUMMARY_FIELD(warnings, "what a kWarn fit or the whole sphere warns of")
      .MAGCAL_SUMMARY_FIELD(model_error_deg,
                            "heading error a restricted model adds, deg (0: symmetric)")
      .MAGCAL_SUMMARY_FIELD(coverage, "the Coverage of the calibrated directions")
      .def_property_readonly(
          "offending_row",
          [](const FitResult& r) -> py::object {
            if (r.summary.offending_sample < 0) return py::none();
            return py::int_(r.summary.offending_sample);
          },
          "the row a refusal is about (a non-finite sample, say), or None")
      .def_property_readonly(
          "offending_line",
          [](const FitResult& r) -> py::object {
            const std::int64_t row = r.summary.offending_sample;
            if (row < 0 || r.input == nullptr ||
                static_cast<std::size_t>(row) >= r.input->samples.line_numbers.size()) {
              return py::none();
            }
            return py::int_(r.input->samples.line_numbers[static_cast<std::size_t>(row)]);
          },
          "its 1-based input line, when fitted to a Samples; else None")
      .def_readonly("samples", &FitResult::input,
                    "the Samples fitted (None for an array)")
      .def(
          "brief_report", [](const FitResult& r) { return r.summary.BriefReport(); },
          "a few lines: status, model, RMS before/after, heading error, coverage")
      .def("to_json", &to_json,
           "The JSON magcal_fit --format json prints (the calibration, the fit, and the "
           "input when fitted to a Samples). Raises ValueError for a refused fit.")
      .def(
          "save",
          [](const FitResult& r, const py::object& path, bool overwrite) {
            const FitSummary& summary = ok_summary(r);
            const Recording* input = r.input.get();
            save_calibration_file(path, summary.calibration, &summary,
                                  input != nullptr ? &input->report : nullptr,
                                  input != nullptr ? &input->samples : nullptr,
                                  overwrite);
          },
          py::arg("path"), py::arg("overwrite") = false,
          "Writes to_json() to path, as magcal_fit -o does (save_calibration): "
          "never over an existing file unless overwrite=True (FileExistsError), never "
          "over a recording in progress (OSError).")
      .def(
          "to_c_header",
          [](const FitResult& r, std::optional<std::string> date_utc) {
            return fit_c_header(ok_summary(r), std::move(date_utc));
          },
          py::arg("date_utc") = py::none(),
          "The C header of magcal_fit --format c-header, its comment stating the "
          "fit's samples, model and predicted heading error.")
      .def("__repr__",
           [](const FitResult& r) {
             return "<Fit " + std::string(magcal::to_string(r.summary.status)) + ": " +
                    r.summary.message + ">";
           })
      .def("__str__", [](const FitResult& r) { return r.summary.BriefReport(); });
}

#undef MAGCAL_SUMMARY_FIELD

}  // namespace

void bind_fit(py::module_& m) {
  bind_status(m);
  bind_coverage(m);
  bind_fit_class(m);
  const FitOptions defaults;
  m.def("fit", &fit, kFitDoc, py::arg("samples"), py::kw_only(),
        py::arg("model") = std::string(magcal::to_string(defaults.model)),
        py::arg("loss") = std::string(magcal::to_string(defaults.loss)),
        py::arg("field") = py::none(), py::arg("field_units") = "",
        py::arg("raw_units") = py::none(),
        py::arg("max_heading_error") = defaults.max_heading_error_deg,
        py::arg("loss_scale") = defaults.loss_scale,
        py::arg("min_coverage") = defaults.min_coverage,
        py::arg("min_samples") = defaults.min_samples,
        py::arg("max_iterations") = defaults.max_iterations,
        py::arg("min_reciprocal_condition") = defaults.min_reciprocal_condition,
        py::arg("refine") = defaults.refine, py::arg("verbose") = defaults.verbose,
        py::arg("weighting") = std::string(magcal::to_string(defaults.weighting)),
        py::arg("inclination") = py::none(),
        py::arg("use_accel") = defaults.accelerometer.use,
        py::arg("use_gyro") = defaults.gyroscope.use,
        py::arg("gyro_pair_seconds") = defaults.gyroscope.pair_seconds,
        py::arg("max_gyro_shift") = defaults.gyroscope.max_shift_ratio);
}

}  // namespace magcal_python
