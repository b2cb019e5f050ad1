#include "web_json.h"

#include <Eigen/Dense>
#include <charconv>
#include <cmath>
#include <nlohmann/json.hpp>

#include "magcal/coverage.h"

namespace magcal::logger {

namespace {

constexpr double kPi = 3.14159265358979323846;

nlohmann::json row_major(const Eigen::Matrix3d& m) {
  nlohmann::json values = nlohmann::json::array();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) values.push_back(m(r, c));
  }
  return values;
}

nlohmann::json fit_json(const FitSummary& fit) {
  nlohmann::json json = {{"status", to_string(fit.status)}, {"ok", fit.ok()}};
  if (!fit.ok()) return json;
  const Calibration& calibration = fit.calibration;
  const double field = calibration.field_strength;
  const Eigen::Vector3d& b = calibration.offset;
  json["centre"] = {b.x(), b.y(), b.z()};
  // The raw-space ellipsoid b + M u. W is symmetric positive definite
  // (Calibration::Validate), so M = F W^-1 exists.
  json["shape"] = row_major(calibration.ellipsoid_shape());
  json["to_unit"] = row_major(calibration.soft_iron / field);
  return json;
}

}  // namespace

std::string hello_json(int coverage_cells, const std::string& save_path) {
  nlohmann::json face_cells = nlohmann::json::array();
  for (int row = 0; row < kGridRows; ++row) {
    const double polar = (row + 0.5) * kPi / kGridRows;
    for (int column = 0; column < kGridColumns; ++column) {
      const double longitude = -kPi + (column + 0.5) * 2.0 * kPi / kGridColumns;
      const Eigen::Vector3d direction(std::sin(polar) * std::cos(longitude),
                                      std::sin(polar) * std::sin(longitude),
                                      std::cos(polar));
      face_cells.push_back(coverage_cell(direction, coverage_cells));
    }
  }
  const nlohmann::json json = {
      {"cells", coverage_cells},
      {"grid",
       {{"rows", kGridRows}, {"columns", kGridColumns}, {"face_cells", face_cells}}},
      {"save_path", save_path}};
  return json.dump();
}

std::string status_json(const LiveSnapshot& snapshot) {
  const StatusWords& w = snapshot.words;
  nlohmann::json json;
  json["words"] = {{"samples", w.samples}, {"rate", w.rate},         {"lost", w.lost},
                   {"bad", w.bad},         {"coverage", w.coverage}, {"rms", w.rms},
                   {"heading", w.heading}, {"fit", w.fit},           {"hint", w.hint},
                   {"device", w.device},   {"motion", w.motion},     {"line", w.line()}};
  json["samples"] = snapshot.samples != nullptr ? snapshot.samples->size() : 0;
  json["rate_hz"] = snapshot.rate_hz;
  json["coverage_percent"] = snapshot.coverage_percent;
  json["coverage_target_percent"] = snapshot.coverage_target_percent;
  json["cell_counts"] =
      snapshot.coverage != nullptr ? snapshot.coverage->counts : std::vector<int>();
  json["fit"] = snapshot.fit != nullptr ? fit_json(*snapshot.fit) : nlohmann::json();
  return json.dump();
}

std::string samples_json(const std::vector<float>& xyz, std::size_t first,
                         std::size_t last) {
  std::string text = "{\"first\":" + std::to_string(first) + ",\"xyz\":[";
  char number[32];
  for (std::size_t i = 3 * first; i < 3 * last; ++i) {
    if (i > 3 * first) text += ',';
    // Non-finite values never reach here (the parser refuses them), but JSON has no
    // text for them: 0 keeps the document valid.
    const float value = std::isfinite(xyz[i]) ? xyz[i] : 0.0f;
    text.append(number, std::to_chars(number, number + sizeof number, value).ptr);
  }
  text += "]}";
  return text;
}

}  // namespace magcal::logger
