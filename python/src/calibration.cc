// magcal.Calibration: the model h = R W (m - b) of calibration.h, its JSON and C header.
#include "magcal/calibration.h"

#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <cerrno>
#include <optional>
#include <string>
#include <vector>

#include "arrays.h"
#include "bindings.h"
#include "magcal/export.h"
#include "magcal/json.h"

namespace magcal_python {
namespace {

using magcal::Calibration;

constexpr const char* kCalibrationDoc = R"(A calibration: h = R W (m - b).

m is a raw sample in raw_units; b (offset) is SUBTRACTED from it (ArduPilot's
COMPASS_OFS is -b); W (soft_iron) is symmetric positive definite and maps raw units to
field_units; R (alignment) is the rotation from the magnetometer's frame to the
accelerometer's, None when not estimated (R = I); |h| is field_strength when the sensor
turns in a uniform field. dip_deg (with dip_source 'estimated' or 'given') is the local
field's inclination, None when unknown; apply() does not use it.

Calibration(offset, soft_iron, field_strength, raw_units="", field_units="",
alignment=None, dip_deg=None, dip_source=None) checks its arguments as the JSON loader
does (finite, W symmetric positive definite, bounded, R a rotation, the dip within +-90
degrees with its source) and raises ValueError naming the one that is not. A
Calibration is immutable; it pickles.)";

Calibration make_calibration(const py::object& offset, const py::object& soft_iron,
                             double field_strength, std::string raw_units,
                             std::string field_units, const py::object& alignment,
                             std::optional<double> dip_deg,
                             std::optional<std::string> dip_source) {
  Calibration c;
  c.offset = vector3_from(offset, "offset");
  c.soft_iron = matrix3_from(soft_iron, "soft_iron");
  c.field_strength = field_strength;
  c.raw_units = std::move(raw_units);
  c.field_units = std::move(field_units);
  if (!alignment.is_none()) c.alignment = matrix3_from(alignment, "alignment");
  if (dip_deg.has_value() != dip_source.has_value()) {
    throw py::value_error("dip_deg and dip_source go together: give both or neither");
  }
  if (dip_deg) {
    magcal::Dip dip;
    dip.degrees = *dip_deg;
    if (*dip_source == "estimated") {
      dip.source = magcal::DipSource::kEstimated;
    } else if (*dip_source == "given") {
      dip.source = magcal::DipSource::kGiven;
    } else {
      throw py::value_error("dip_source is '" + *dip_source +
                            "', expected 'estimated' or 'given'");
    }
    c.dip = dip;
  }
  std::string why;
  if (!c.Validate(&why)) throw py::value_error("invalid calibration: " + why);
  return c;
}

Calibration from_json(const std::string& text) {
  Calibration c;
  std::string why;
  if (!magcal::calibration_from_json(text, &c, &why)) throw py::value_error(why);
  return c;
}

Calibration load(const py::object& path) {
  Calibration c;
  std::string why;
  if (!magcal::load_calibration(path_string(path), &c, &why)) throw py::value_error(why);
  return c;
}

std::string c_header(const Calibration& c, const magcal::ExportInfo& info) {
  std::string header, why;
  if (!magcal::to_c_header(c, info, &header, &why)) throw py::value_error(why);
  return header;
}

// h = R W (m - b) for an (N, 3) array, or for one sample of shape (3,).
py::array apply(const Calibration& c, const py::object& samples) {
  py::array probe = py::array::ensure(samples);
  if (probe && probe.ndim() == 1) {
    const Eigen::Vector3d h = c.apply(vector3_from(samples, "samples"));
    return py::array_t<double>(3, h.data());  // a copy
  }
  const RawSamples raw(samples, "samples");
  const RawView view = raw.view();
  py::array_t<double> out({static_cast<py::ssize_t>(view.cols()), py::ssize_t{3}});
  Eigen::Map<Eigen::Matrix3Xd> calibrated(out.mutable_data(), 3, view.cols());
  {
    py::gil_scoped_release release;
    calibrated.noalias() = c.soft_iron * (view.colwise() - c.offset);
    if (c.alignment) calibrated = *c.alignment * calibrated;  // R last, as apply()
  }
  return std::move(out);
}

std::vector<std::vector<double>> rows_of(const Eigen::Matrix3d& m) {
  std::vector<std::vector<double>> rows(3);
  for (int r = 0; r < 3; ++r) {
    for (int col = 0; col < 3; ++col) rows[r].push_back(m(r, col));
  }
  return rows;
}

py::object repr(const Calibration& c) {
  const std::vector<double> offset(c.offset.data(), c.offset.data() + 3);
  py::str text = py::str(
                     "Calibration(offset={!r}, soft_iron={!r}, field_strength={!r}, "
                     "raw_units={!r}, field_units={!r}")
                     .format(offset, rows_of(c.soft_iron), c.field_strength, c.raw_units,
                             c.field_units);
  std::string out = text.cast<std::string>();
  if (c.alignment) {
    out += py::str(", alignment={!r}").format(rows_of(*c.alignment)).cast<std::string>();
  }
  if (c.dip) {
    out += py::str(", dip_deg={!r}, dip_source={!r}")
               .format(c.dip->degrees, magcal::to_string(c.dip->source))
               .cast<std::string>();
  }
  return py::str(out + ")");
}

bool equal(const Calibration& a, const Calibration& b) {
  const bool same_dip =
      a.dip.has_value() == b.dip.has_value() &&
      (!a.dip || (a.dip->degrees == b.dip->degrees && a.dip->source == b.dip->source));
  return a.offset == b.offset && a.soft_iron == b.soft_iron &&
         a.field_strength == b.field_strength && a.raw_units == b.raw_units &&
         a.field_units == b.field_units && a.alignment == b.alignment && same_dip;
}

}  // namespace

std::string path_string(py::handle path) {
  return py::module_::import("os").attr("fspath")(path).cast<std::string>();
}

void save_calibration_file(py::handle path, const Calibration& calibration,
                           const magcal::FitSummary* summary,
                           const magcal::ReadReport* read_report,
                           const magcal::Samples* samples, bool overwrite) {
  const std::string target = path_string(path);
  std::string error;
  magcal::SaveStatus status;
  {
    py::gil_scoped_release release;
    status = magcal::save_calibration(target, calibration, summary, read_report, samples,
                                      overwrite, &error);
  }
  switch (status) {
    case magcal::SaveStatus::kSaved:
      return;
    case magcal::SaveStatus::kExists:
      // FileExistsError(errno, message, filename), as open(path, "x") raises it.
      PyErr_SetObject(PyExc_FileExistsError, py::make_tuple(EEXIST, error, target).ptr());
      throw py::error_already_set();
    case magcal::SaveStatus::kInProgress:
      PyErr_SetObject(PyExc_OSError, py::make_tuple(EBUSY, error, target).ptr());
      throw py::error_already_set();
    case magcal::SaveStatus::kFailed:
      break;
  }
  PyErr_SetString(PyExc_OSError, error.c_str());
  throw py::error_already_set();
}

void bind_calibration(py::module_& m) {
  py::class_<Calibration>(m, "Calibration", kCalibrationDoc)
      .def(py::init(&make_calibration), py::arg("offset"), py::arg("soft_iron"),
           py::arg("field_strength"), py::arg("raw_units") = "",
           py::arg("field_units") = "", py::arg("alignment") = py::none(),
           py::arg("dip_deg") = py::none(), py::arg("dip_source") = py::none())
      .def_property_readonly(
          "offset",
          [](const Calibration& c) { return read_only(py::array(py::cast(c.offset))); },
          "b: hard-iron offset, shape (3,), raw_units. Subtracted from the raw sample.")
      .def_property_readonly(
          "soft_iron",
          [](const Calibration& c) {
            return read_only(py::array(py::cast(c.soft_iron)));
          },
          "W: symmetric positive-definite soft-iron matrix, shape (3, 3), field_units "
          "per raw unit.")
      .def_property_readonly(
          "alignment",
          [](const Calibration& c) -> py::object {
            if (!c.alignment) return py::none();
            return read_only(py::array(py::cast(*c.alignment)));
          },
          "R: the rotation from the magnetometer's frame to the accelerometer's, shape "
          "(3, 3), applied after W; None when not estimated (R = I).")
      .def_property_readonly(
          "dip_deg",
          [](const Calibration& c) -> std::optional<double> {
            if (!c.dip) return std::nullopt;
            return c.dip->degrees;
          },
          "The local field's dip (inclination), degrees below the horizontal; None when "
          "unknown.")
      .def_property_readonly(
          "dip_source",
          [](const Calibration& c) -> std::optional<std::string> {
            if (!c.dip) return std::nullopt;
            return std::string(magcal::to_string(c.dip->source));
          },
          "Where dip_deg comes from: 'estimated' (fitted) or 'given'; None without a "
          "dip.")
      .def_readonly("field_strength", &Calibration::field_strength,
                    "|h|: the local field strength in field_units (given to fit(), or "
                    "the fitted radius).")
      .def_readonly("raw_units", &Calibration::raw_units,
                    "Units of the raw samples, e.g. 'uT'; '' when unknown.")
      .def_readonly("field_units", &Calibration::field_units,
                    "Units of the calibrated field: those of fit(field_units=) when a "
                    "field was given, else raw_units.")
      .def("apply", &apply, py::arg("samples"),
           "h = R W (m - b) for each row of an (N, 3) array of raw samples (any real "
           "dtype and order), or for one sample of shape (3,). Returns float64 of the "
           "same shape. The GIL is released while it computes.")
      .def(
          "to_json", [](const Calibration& c) { return magcal::to_json(c); },
          "The calibration alone as JSON, as magcal_fit writes it without the fit and "
          "input sections: format 'magcal-calibration/1' without alignment and dip "
          "(readable by older magcal), '/2' with either.")
      .def_static("from_json", &from_json, py::arg("text"),
                  "Parses and validates a calibration JSON as magcal_fit --apply does. "
                  "Raises ValueError naming the field that is wrong.")
      .def(
          "save",
          [](const Calibration& c, const py::object& path, bool overwrite) {
            save_calibration_file(path, c, nullptr, nullptr, nullptr, overwrite);
          },
          py::arg("path"), py::arg("overwrite") = false,
          "Writes to_json() to path as magcal's tools write their outputs "
          "(save_calibration: a temporary file, then a rename). Refuses "
          "(FileExistsError) to replace an existing file unless overwrite=True, and a "
          "recording in progress always (OSError).")
      .def_static("load", &load, py::arg("path"),
                  "Reads a calibration JSON file (magcal_fit -o writes one) with the "
                  "loader's validation. Raises ValueError naming the file and the field.")
      .def(
          "to_c_header",
          [](const Calibration& c, std::optional<std::string> date_utc) {
            magcal::ExportInfo info;
            info.date_utc = date_utc ? *date_utc : magcal::utc_now_iso8601();
            return c_header(c, info);
          },
          py::arg("date_utc") = py::none(),
          "A C header of floats for firmware (MAGCAL_CAL_OFFSET, MAGCAL_CAL_SOFT_IRON, "
          "MAGCAL_CAL_ALIGNMENT, MAGCAL_CAL_FIELD_STRENGTH), as magcal_fit --format "
          "c-header writes it. "
          "date_utc defaults to now. Fit.to_c_header() also states the fit's figures.")
      .def("__repr__", &repr)
      .def("__eq__", &equal, py::is_operator())
      .def(py::pickle([](const Calibration& c) { return magcal::to_json(c); },
                      [](const std::string& text) { return from_json(text); }));
}

// Used by Fit.to_c_header().
std::string fit_c_header(const magcal::FitSummary& summary,
                         std::optional<std::string> date_utc) {
  const magcal::ExportInfo info =
      magcal::export_info(summary, date_utc ? *date_utc : magcal::utc_now_iso8601());
  return c_header(summary.calibration, info);
}

}  // namespace magcal_python
