#include "support/real_trial.h"

#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <random>
#include <string_view>

#include "support/inertial_log.h"

namespace magcal::test_support {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kRadToDeg = 180.0 / kPi;

// The columns a BROAD *_imu_dec4.csv file must have, in the order they are stored.
constexpr std::array<const char*, 15> kColumns = {
    "t_s",         "acc_x_mps2",  "acc_y_mps2", "acc_z_mps2", "gyr_x_radps",
    "gyr_y_radps", "gyr_z_radps", "mag_x_uT",   "mag_y_uT",   "mag_z_uT",
    "opt_qw",      "opt_qx",      "opt_qy",     "opt_qz",     "movement"};
constexpr int kFirstQuaternionColumn = 10;
// A unit quaternion written with six decimals has a norm within 1e-5 of 1; 1e-3 leaves a
// factor 100 and still catches a column mix-up.
constexpr double kMaxQuaternionNormError = 1e-3;

std::vector<std::string_view> split_commas(std::string_view line) {
  std::vector<std::string_view> fields;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = line.find(',', start);
    fields.push_back(line.substr(start, comma - start));
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  return fields;
}

std::string_view trimmed(std::string_view text) {
  while (!text.empty() && (text.back() == '\r' || text.back() == ' ')) {
    text.remove_suffix(1);
  }
  while (!text.empty() && text.front() == ' ') text.remove_prefix(1);
  return text;
}

// strtod on the whole field (it accepts "nan"); false when anything is left over.
bool parse_number(std::string_view field, double* value) {
  const std::string text(trimmed(field));
  if (text.empty()) return false;
  char* end = nullptr;
  *value = std::strtod(text.c_str(), &end);
  return end == text.c_str() + text.size();
}

TrialLoad malformed(const std::filesystem::path& csv, std::int64_t line,
                    const std::string& why) {
  return {TrialStatus::kMalformed,
          csv.string() + ":" + std::to_string(line) + ": " + why};
}

// One row of kColumns.size() values, in kColumns order.
using Row = std::array<double, kColumns.size()>;

// Parses one data line into row, or explains why not.
bool parse_row(std::string_view line, const std::array<std::size_t, 15>& index,
               std::size_t header_fields, Row* row, std::string* why) {
  const std::vector<std::string_view> fields = split_commas(line);
  if (fields.size() != header_fields) {
    *why = std::to_string(fields.size()) + " fields, the header has " +
           std::to_string(header_fields);
    return false;
  }
  for (std::size_t k = 0; k < kColumns.size(); ++k) {
    double value = 0.0;
    if (!parse_number(fields[index[k]], &value)) {
      *why = std::string(kColumns[k]) + ": not a number ('" +
             std::string(trimmed(fields[index[k]])) + "')";
      return false;
    }
    const bool quaternion = k >= kFirstQuaternionColumn && k < kFirstQuaternionColumn + 4;
    if (!std::isfinite(value) && !(quaternion && std::isnan(value))) {
      *why = std::string(kColumns[k]) + ": not a finite number";
      return false;
    }
    (*row)[k] = value;
  }
  return true;
}

// Stores row into sample i of trial, checking the quaternion.
bool store_row(const Row& row, Eigen::Index i, RealTrial* trial, std::string* why) {
  trial->time_s[i] = row[0];
  trial->acc_mps2.col(i) << row[1], row[2], row[3];
  trial->gyr_radps.col(i) << row[4], row[5], row[6];
  trial->mag_uT.col(i) << row[7], row[8], row[9];
  const Eigen::Vector4d q(row[10], row[11], row[12], row[13]);
  const int nan_count = static_cast<int>(q.array().isNaN().count());
  if (nan_count == 4) {
    trial->body_to_enu[i] = Eigen::Quaterniond::Identity();
    trial->has_attitude[i] = false;
  } else if (nan_count > 0) {
    *why = "opt_qw..opt_qz: partly NaN (all four are NaN where tracking was lost)";
    return false;
  } else {
    if (!(std::abs(q.norm() - 1.0) <= kMaxQuaternionNormError)) {
      *why =
          "opt_qw..opt_qz: norm " + std::to_string(q.norm()) + ", not a unit quaternion";
      return false;
    }
    trial->body_to_enu[i] = Eigen::Quaterniond(q(0), q(1), q(2), q(3)).normalized();
    trial->has_attitude[i] = true;
  }
  if (row[14] != 0.0 && row[14] != 1.0) {
    *why = "movement: expected 0 or 1";
    return false;
  }
  trial->movement[i] = static_cast<int>(row[14]);
  return true;
}

// Uniform in [low, high) from 53 bits of the engine: std::mt19937_64's output is fixed
// by the standard, std::uniform_real_distribution's is not.
double uniform(std::mt19937_64* rng, double low, double high) {
  return low + (high - low) * (static_cast<double>((*rng)() >> 11) * 0x1.0p-53);
}

// Shoemake's uniform random rotation from three uniforms.
Eigen::Quaterniond random_rotation(std::mt19937_64* rng) {
  const double u1 = uniform(rng, 0.0, 1.0), u2 = uniform(rng, 0.0, 1.0),
               u3 = uniform(rng, 0.0, 1.0);
  const double a = std::sqrt(1.0 - u1), b = std::sqrt(u1);
  return Eigen::Quaterniond(b * std::cos(2.0 * kPi * u3), a * std::sin(2.0 * kPi * u2),
                            a * std::cos(2.0 * kPi * u2), b * std::sin(2.0 * kPi * u3));
}

}  // namespace

Eigen::Index RealTrial::attitude_count() const {
  return static_cast<Eigen::Index>(
      std::count(has_attitude.begin(), has_attitude.end(), true));
}

namespace {

struct BroadFile {
  const char* name;
  const char* relative_path;
  std::int64_t rows;
};

const BroadFile& broad_file(BroadTrial trial) {
  static const BroadFile kFiles[] = {
      {"broad_trial02", "broad_trial02/02_undisturbed_slow_rotation_B_imu_dec4.csv",
       13310},
      {"broad_trial21", "broad_trial21/21_undisturbed_fast_combined_imu_dec4.csv", 13403},
  };
  return kFiles[trial == BroadTrial::k02SlowRotation ? 0 : 1];
}

}  // namespace

const char* to_string(BroadTrial trial) { return broad_file(trial).name; }

std::string relative_path(BroadTrial trial) { return broad_file(trial).relative_path; }

std::int64_t expected_rows(BroadTrial trial) { return broad_file(trial).rows; }

std::filesystem::path real_data_dir() { return MAGCAL_REAL_DATA_DIR; }

TrialLoad load_trial(const std::filesystem::path& csv, RealTrial* trial) {
  std::error_code error;
  if (!std::filesystem::exists(csv, error)) {
    return {TrialStatus::kAbsent, csv.string() + " does not exist"};
  }
  std::ifstream input(csv);
  if (!input) return {TrialStatus::kMalformed, csv.string() + ": cannot be opened"};
  std::string line;
  if (!std::getline(input, line)) return malformed(csv, 1, "empty file, no header");
  const std::vector<std::string_view> header = split_commas(trimmed(line));
  std::array<std::size_t, kColumns.size()> index{};
  for (std::size_t k = 0; k < kColumns.size(); ++k) {
    const auto found = std::find(header.begin(), header.end(), kColumns[k]);
    if (found == header.end()) {
      return malformed(csv, 1, std::string("header has no column ") + kColumns[k]);
    }
    index[k] = static_cast<std::size_t>(found - header.begin());
  }
  std::vector<Row> rows;
  std::vector<std::int64_t> row_lines;  // 1-based line number of each row
  std::int64_t line_number = 1;
  while (std::getline(input, line)) {
    ++line_number;
    const std::string_view text = trimmed(line);
    if (text.empty()) continue;
    Row row{};
    std::string why;
    if (!parse_row(text, index, header.size(), &row, &why)) {
      return malformed(csv, line_number, why);
    }
    rows.push_back(row);
    row_lines.push_back(line_number);
  }
  if (rows.empty()) return malformed(csv, line_number, "no data rows after the header");

  const Eigen::Index n = static_cast<Eigen::Index>(rows.size());
  RealTrial loaded;
  loaded.name = csv.parent_path().filename().string();
  if (loaded.name.empty()) loaded.name = csv.stem().string();
  loaded.time_s.resize(rows.size());
  loaded.acc_mps2.resize(3, n);
  loaded.gyr_radps.resize(3, n);
  loaded.mag_uT.resize(3, n);
  loaded.body_to_enu.resize(rows.size());
  loaded.has_attitude.resize(rows.size());
  loaded.movement.resize(rows.size());
  for (Eigen::Index i = 0; i < n; ++i) {
    const std::size_t k = static_cast<std::size_t>(i);
    std::string why;
    if (!store_row(rows[k], i, &loaded, &why)) return malformed(csv, row_lines[k], why);
  }
  *trial = std::move(loaded);
  return {TrialStatus::kOk, ""};
}

TrialLoad load_broad_trial(BroadTrial which, RealTrial* trial) {
  const std::filesystem::path folder = real_data_dir();
  const std::filesystem::path csv = folder / relative_path(which);
  TrialLoad load = load_trial(csv, trial);
  if (load.status == TrialStatus::kAbsent) {
    load.message = "real data not found: " + csv.string() +
                   " (the BROAD trials live in ../shared/data/real from the repository "
                   "root; configure with -DMAGCAL_REAL_DATA_DIR=<folder> to point there)";
  } else if (load.ok()) {
    trial->name = to_string(which);
  }
  return load;
}

RealTrial synthetic_trial(Trajectory trajectory, std::int64_t samples, double field_uT,
                          double inclination_deg, std::uint64_t seed) {
  SimulationOptions options;
  options.truth = Calibration();
  options.truth.field_strength = field_uT;
  options.truth.raw_units = options.truth.field_units = "uT";
  options.trajectory = trajectory;
  options.samples = samples;
  options.inclination_deg = inclination_deg;
  options.noise_sigma = 0.0;
  options.quantisation = 0.0;
  options.seed = seed;
  const Simulation simulation = simulate(options);
  // World x north, y west, z up -> ENU: a quarter turn about up maps north (1, 0, 0)
  // to (0, 1, 0) and west (0, 1, 0) to (-1, 0, 0).
  const Eigen::Quaterniond enu_from_nwu(
      Eigen::AngleAxisd(0.5 * kPi, Eigen::Vector3d::UnitZ()));
  RealTrial trial;
  trial.name = std::string("synthetic ") + magcal::to_string(trajectory);
  trial.mag_uT = simulation.raw;
  const Eigen::Index n = trial.mag_uT.cols();
  trial.time_s = simulation.time_s;
  trial.acc_mps2.resize(3, n);
  trial.gyr_radps = Eigen::Matrix3Xd::Zero(3, n);
  trial.body_to_enu.resize(static_cast<std::size_t>(n));
  trial.has_attitude.assign(static_cast<std::size_t>(n), true);
  trial.movement.assign(static_cast<std::size_t>(n), 1);
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Quaterniond& body_to_nwu = simulation.orientations[i];
    trial.body_to_enu[i] = (enu_from_nwu * body_to_nwu).normalized();
    trial.acc_mps2.col(i) = 9.81 * (body_to_nwu.conjugate() * Eigen::Vector3d::UnitZ());
  }
  return trial;
}

Eigen::Matrix3Xd Distortion::apply(
    const Eigen::Ref<const Eigen::Matrix3Xd>& m_true_uT) const {
  return (scale * m_true_uT).colwise() + offset;
}

Calibration Distortion::truth(double field_strength_uT) const {
  Calibration calibration;
  calibration.offset = offset;
  calibration.soft_iron = scale.inverse();
  calibration.soft_iron =
      0.5 * (calibration.soft_iron + calibration.soft_iron.transpose()).eval();
  calibration.field_strength = field_strength_uT;
  calibration.raw_units = calibration.field_units = "uT";
  return calibration;
}

Samples distorted_samples(const RealTrial& trial, const Distortion& distortion) {
  return inertial_log(distortion.apply(trial.mag_uT), trial.acc_mps2, trial.gyr_radps,
                      trial.time_s);
}

RealTrial level_part(const RealTrial& trial, double max_tilt_deg) {
  RealTrial level;
  level.name =
      trial.name + " (tilt < " + std::to_string(static_cast<int>(max_tilt_deg)) + " deg)";
  std::vector<Eigen::Index> keep;
  const double min_up = std::cos(max_tilt_deg * 3.14159265358979323846 / 180.0);
  for (Eigen::Index i = 0; i < trial.size(); ++i) {
    const auto k = static_cast<std::size_t>(i);
    if (!trial.has_attitude[k]) continue;
    if ((trial.body_to_enu[k] * Eigen::Vector3d::UnitZ()).z() >= min_up)
      keep.push_back(i);
  }
  const auto n = static_cast<Eigen::Index>(keep.size());
  level.acc_mps2.resize(3, n);
  level.gyr_radps.resize(3, n);
  level.mag_uT.resize(3, n);
  for (Eigen::Index j = 0; j < n; ++j) {
    const Eigen::Index i = keep[static_cast<std::size_t>(j)];
    const auto k = static_cast<std::size_t>(i);
    level.time_s.push_back(trial.time_s[k]);
    level.acc_mps2.col(j) = trial.acc_mps2.col(i);
    level.gyr_radps.col(j) = trial.gyr_radps.col(i);
    level.mag_uT.col(j) = trial.mag_uT.col(i);
    level.body_to_enu.push_back(trial.body_to_enu[k]);
    level.has_attitude.push_back(true);
    level.movement.push_back(trial.movement[k]);
  }
  return level;
}

Distortion draw_distortion(std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  const Eigen::Matrix3d rotation = random_rotation(&rng).toRotationMatrix();
  Eigen::Vector3d eigenvalues;
  for (int k = 0; k < 3; ++k) eigenvalues(k) = uniform(&rng, 0.8, 1.25);
  Distortion distortion;
  distortion.scale = rotation * eigenvalues.asDiagonal() * rotation.transpose();
  distortion.scale = 0.5 * (distortion.scale + distortion.scale.transpose()).eval();
  for (int k = 0; k < 3; ++k) distortion.offset(k) = uniform(&rng, -60.0, 60.0);
  return distortion;
}

double heading_rad(const Eigen::Vector3d& enu) { return std::atan2(enu.x(), enu.y()); }

double heading_error_deg(const RealTrial& trial,
                         const Eigen::Ref<const Eigen::Matrix3Xd>& distorted,
                         const Calibration& estimate) {
  assert(distorted.cols() == trial.size());
  double sum_squares = 0.0;
  std::int64_t count = 0;
  for (Eigen::Index i = 0; i < trial.size(); ++i) {
    if (!trial.has_attitude[i]) continue;
    const Eigen::Quaterniond& body_to_enu = trial.body_to_enu[i];
    const double estimated = heading_rad(body_to_enu * estimate.apply(distorted.col(i)));
    const double truth = heading_rad(body_to_enu * trial.mag_uT.col(i));
    const double difference = std::remainder(estimated - truth, 2.0 * kPi);
    sum_squares += difference * difference;
    ++count;
  }
  assert(count > 0);
  return kRadToDeg * std::sqrt(sum_squares / static_cast<double>(count));
}

WorldSpread world_spread_deg(const RealTrial& trial,
                             const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
                             const Calibration& calibration, double max_rate_radps) {
  assert(raw.cols() == trial.size());
  std::vector<Eigen::Vector3d> world;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (Eigen::Index i = 0; i < trial.size(); ++i) {
    if (!trial.has_attitude[i] || !(trial.gyr_radps.col(i).norm() <= max_rate_radps)) {
      continue;
    }
    world.push_back(trial.body_to_enu[i] * calibration.apply(raw.col(i)).normalized());
    sum += world.back();
  }
  WorldSpread spread;
  spread.samples = static_cast<std::int64_t>(world.size());
  if (world.empty() || !(sum.norm() > 0.0)) {
    spread.direction_deg = spread.heading_deg = std::numeric_limits<double>::quiet_NaN();
    return spread;
  }
  const Eigen::Vector3d mean = sum.normalized();
  // Headings about the mean direction's, then demeaned: the RMS about their own mean.
  const double reference = heading_rad(mean);
  double angle_squares = 0.0, heading_sum = 0.0, heading_squares = 0.0;
  for (const Eigen::Vector3d& direction : world) {
    const double angle = std::atan2(direction.cross(mean).norm(), direction.dot(mean));
    angle_squares += angle * angle;
    const double heading = std::remainder(heading_rad(direction) - reference, 2.0 * kPi);
    heading_sum += heading;
    heading_squares += heading * heading;
  }
  const double n = static_cast<double>(world.size());
  const double heading_mean = heading_sum / n;
  spread.direction_deg = kRadToDeg * std::sqrt(angle_squares / n);
  spread.heading_deg =
      kRadToDeg *
      std::sqrt(std::max(0.0, heading_squares / n - heading_mean * heading_mean));
  return spread;
}

}  // namespace magcal::test_support
