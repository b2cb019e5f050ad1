// ahrs_heading: tilt-compensated compass heading from a raw IMU log and a magcal
// calibration, against ground truth when the log has it.
//
//   ahrs_heading --simulate DIR
//       writes a synthetic MPU-9250 data set with known truth: DIR/calibration_log.csv (a
//       full tumble, magnetometer only, for magcal_fit), DIR/imu_log.csv (a device kept
//       within 30 degrees of level, turning through every heading: accelerometer,
//       magnetometer and true orientation) and DIR/truth.json (the true calibration).
//   ahrs_heading LOG CAL.json [options]
//       computes the heading of every usable sample with the raw magnetometer and with
//       the calibrated one, and reports both errors against the truth quaternion.
//
// Frames (docs/model.md). Heading is that of the accelerometer frame's x axis, clockwise
// from magnetic north, tilt-compensated with the accelerometer: at rest it reads +g along
// the body's up direction u, so north n = h - (h.u) u, east e = n x u and
// heading = atan2(x.e, x.n). The magnetometer must be in the accelerometer's frame first:
// on an MPU-9250 the AK8963's axes are not the accelerometer's,
//   accel x = AK8963 y,   accel y = AK8963 x,   accel z = -AK8963 z   (--mag-frame
//   ak8963)
// and calibration (in the AK8963's own frame, as magcal fits it) comes before that
// mapping. A calibration with an alignment R (h = R W (m - b), fitted with the
// accelerometer) already puts h in the accelerometer's frame: then --mag-frame maps only
// the raw samples of the uncalibrated comparison, never h a second time. The truth
// quaternion (w, x, y, z) rotates accelerometer-frame vectors into a world frame
// east-north-up (BROAD's optical frame; --truth-frame nwu for north-west-up).
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "magcal/calibration.h"
#include "magcal/json.h"
#include "magcal/read.h"
#include "magcal/simulate.h"

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = 180.0 / kPi;

// Accelerometer-frame components of an AK8963-frame vector.
Eigen::Vector3d ak8963_to_accel(const Eigen::Vector3d& v) {
  return {v.y(), v.x(), -v.z()};
}

// Heading of the body x axis, radians clockwise from the north of `field` (body frame),
// tilt-compensated with the body up direction `up`. NaN when x is too close to vertical.
double tilt_compensated_heading(const Eigen::Vector3d& field, const Eigen::Vector3d& up,
                                double max_pitch_rad) {
  const Eigen::Vector3d u = up.normalized();
  const Eigen::Vector3d x = Eigen::Vector3d::UnitX();
  if (std::fabs(x.dot(u)) > std::sin(max_pitch_rad)) return std::nan("");
  const Eigen::Vector3d north = field - field.dot(u) * u;
  const Eigen::Vector3d east = north.cross(u);
  return std::atan2(x.dot(east), x.dot(north));
}

// Heading of the body x axis in the world frame of `body_to_world`: enu or nwu.
double true_heading(const Eigen::Quaterniond& body_to_world, bool enu) {
  const Eigen::Vector3d v = body_to_world * Eigen::Vector3d::UnitX();
  const double north = enu ? v.y() : v.x();
  const double east = enu ? v.x() : -v.y();
  return std::atan2(east, north);
}

double wrap_pi(double angle) { return std::remainder(angle, 2 * kPi); }

std::vector<std::string> split(const std::string& text, char separator) {
  std::vector<std::string> parts;
  std::stringstream stream(text);
  for (std::string part; std::getline(stream, part, separator);) parts.push_back(part);
  return parts;
}

// Columns `names` of a comma-separated file with a header row, keyed by 1-based line
// number; rows where any of them is missing or not finite are left out.
bool read_columns(const std::string& path, const std::vector<std::string>& names,
                  std::map<std::int64_t, std::vector<double>>* rows, std::string* error) {
  std::ifstream in(path);
  if (!in) {
    *error = "cannot open " + path;
    return false;
  }
  std::string line;
  std::int64_t line_number = 0;
  std::vector<int> index;
  while (std::getline(in, line)) {
    ++line_number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    const std::vector<std::string> fields = split(line, ',');
    if (index.empty()) {
      for (const std::string& name : names) {
        const auto at = std::find(fields.begin(), fields.end(), name);
        if (at == fields.end()) {
          *error = path + ": no column '" + name + "' in the header on line " +
                   std::to_string(line_number);
          return false;
        }
        index.push_back(static_cast<int>(at - fields.begin()));
      }
      continue;
    }
    std::vector<double> values;
    for (int i : index) {
      if (i >= static_cast<int>(fields.size())) break;
      char* end = nullptr;
      const double value = std::strtod(fields[i].c_str(), &end);
      if (end == fields[i].c_str() || !std::isfinite(value)) break;
      values.push_back(value);
    }
    if (values.size() == names.size()) (*rows)[line_number] = values;
  }
  return true;
}

struct Stats {
  int count = 0;
  double rms = 0, p50 = 0, p95 = 0, max = 0, mean_offset = 0;
};

// Statistics of |error| in degrees; with remove_offset, first subtract the circular mean
// of the errors (a constant: e.g. magnetic declination, or an unknown yaw between the
// truth's world frame and magnetic north).
Stats error_stats(std::vector<double> errors, bool remove_offset) {
  Stats stats;
  stats.count = static_cast<int>(errors.size());
  if (errors.empty()) return stats;
  double s = 0, c = 0;
  for (double e : errors) {
    s += std::sin(e);
    c += std::cos(e);
  }
  stats.mean_offset = std::atan2(s, c) * kDeg;
  double sum_sq = 0;
  for (double& e : errors) {
    if (remove_offset) e = wrap_pi(e - stats.mean_offset / kDeg);
    e = std::fabs(e) * kDeg;
    sum_sq += e * e;
  }
  std::sort(errors.begin(), errors.end());
  stats.rms = std::sqrt(sum_sq / errors.size());
  stats.p50 = errors[errors.size() / 2];
  stats.p95 = errors[std::min(errors.size() - 1, errors.size() * 95 / 100)];
  stats.max = errors.back();
  return stats;
}

int usage(const char* why) {
  std::fprintf(
      stderr,
      "%s\n"
      "usage: ahrs_heading --simulate DIR\n"
      "       ahrs_heading LOG CAL.json [--mag-frame same|ak8963]\n"
      "           [--acc-columns X,Y,Z] [--mag-columns X,Y,Z]\n"
      "           [--truth-quaternion W,X,Y,Z] [--truth-frame enu|nwu]\n"
      "           [--gyro-columns X,Y,Z] [--max-rate RAD_PER_S]\n"
      "           [--max-accel-deviation F] [--max-pitch DEG] [--remove-mean-offset]\n",
      why);
  return 2;
}

void write_csv_row(std::FILE* out, const std::vector<double>& values) {
  for (std::size_t i = 0; i < values.size(); ++i) {
    std::fprintf(out, i == 0 ? "%.9g" : ",%.9g", values[i]);
  }
  std::fprintf(out, "\n");
}

int simulate_data_set(const std::string& dir) {
  const magcal::Calibration truth = magcal::thesis_truth();
  magcal::SimulationOptions tumble;
  tumble.truth = truth;
  tumble.trajectory = magcal::Trajectory::kTumble;
  tumble.seed = 1;
  magcal::SimulationOptions level = tumble;
  level.trajectory = magcal::Trajectory::kYawOnly;
  level.max_tilt_deg = 30.0;
  level.samples = 5000;
  level.seed = 2;

  const std::string calibration_path = dir + "/calibration_log.csv";
  std::FILE* out = std::fopen(calibration_path.c_str(), "w");
  if (out == nullptr) {
    std::fprintf(stderr, "cannot write %s (does %s exist?)\n", calibration_path.c_str(),
                 dir.c_str());
    return 1;
  }
  const magcal::Simulation calibration_data = magcal::simulate(tumble);
  std::fprintf(out, "t_s,mag_x_uT,mag_y_uT,mag_z_uT\n");
  for (Eigen::Index i = 0; i < calibration_data.raw.cols(); ++i) {
    write_csv_row(out, {calibration_data.time_s[i], calibration_data.raw(0, i),
                        calibration_data.raw(1, i), calibration_data.raw(2, i)});
  }
  std::fclose(out);

  // The simulator's body frame is the magnetometer's (AK8963); its world is
  // north-west-up. Accelerometer frame: v_accel = P v_ak8963 (P below, a rotation); world
  // east-north-up: v_enu = C v_nwu. So accel_to_enu = C * ak8963_to_nwu * P^T.
  Eigen::Matrix3d P;
  P << 0, 1, 0, 1, 0, 0, 0, 0, -1;
  Eigen::Matrix3d C;
  C << 0, -1, 0, 1, 0, 0, 0, 0, 1;
  const double g = 9.80665;
  const double accel_noise = 0.02;  // m/s^2 RMS per axis: MPU-9250 at about 50 Hz
  std::srand(3);
  auto gaussian = [] {  // Box-Muller from rand(): reproducible and good enough here
    const double u1 = (std::rand() + 1.0) / (RAND_MAX + 2.0);
    const double u2 = (std::rand() + 1.0) / (RAND_MAX + 2.0);
    return std::sqrt(-2 * std::log(u1)) * std::cos(2 * kPi * u2);
  };
  const magcal::Simulation imu = magcal::simulate(level);
  const std::string imu_path = dir + "/imu_log.csv";
  out = std::fopen(imu_path.c_str(), "w");
  std::fprintf(out,
               "t_s,acc_x_mps2,acc_y_mps2,acc_z_mps2,mag_x_uT,mag_y_uT,mag_z_uT,"
               "opt_qw,opt_qx,opt_qy,opt_qz\n");
  for (Eigen::Index i = 0; i < imu.raw.cols(); ++i) {
    const Eigen::Matrix3d accel_to_enu =
        C * imu.orientations[i].toRotationMatrix() * P.transpose();
    const Eigen::Quaterniond q(accel_to_enu);
    const Eigen::Vector3d acc =
        g * accel_to_enu.transpose() * Eigen::Vector3d::UnitZ() +
        accel_noise * Eigen::Vector3d(gaussian(), gaussian(), gaussian());
    write_csv_row(out, {imu.time_s[i], acc.x(), acc.y(), acc.z(), imu.raw(0, i),
                        imu.raw(1, i), imu.raw(2, i), q.w(), q.x(), q.y(), q.z()});
  }
  std::fclose(out);

  std::ofstream(dir + "/truth.json") << magcal::to_json(truth) << "\n";
  std::printf("wrote %s (%lld samples, tumble), %s (%lld samples, tilt <= 30 deg), %s\n",
              calibration_path.c_str(),
              static_cast<long long>(calibration_data.raw.cols()), imu_path.c_str(),
              static_cast<long long>(imu.raw.cols()), (dir + "/truth.json").c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> positional;
  std::string mag_frame = "same", truth_frame = "enu";
  std::string acc_columns = "acc_x_mps2,acc_y_mps2,acc_z_mps2";
  std::string truth_columns = "opt_qw,opt_qx,opt_qy,opt_qz";
  std::string mag_columns;
  std::string gyro_columns = "gyr_x_radps,gyr_y_radps,gyr_z_radps";
  double max_accel_deviation =
      0.05;                     // |a| within 5 % of g: quasi-static, tilt from gravity
  double max_pitch_deg = 60.0;  // beyond it the x axis is too near vertical
  // Turning faster than this (rad/s), the accelerometer also feels centripetal and
  // tangential acceleration, so it no longer gives the tilt. 0.3 rad/s = 17 deg/s.
  double max_rate = 0.3;
  bool remove_offset = false;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    auto value = [&](std::string* out) {
      if (i + 1 >= argc) return false;
      *out = argv[++i];
      return true;
    };
    std::string text;
    if (arg == "--simulate") {
      if (!value(&text)) return usage("--simulate needs a folder");
      return simulate_data_set(text);
    } else if (arg == "--mag-frame") {
      if (!value(&mag_frame) || (mag_frame != "same" && mag_frame != "ak8963")) {
        return usage("--mag-frame is same or ak8963");
      }
    } else if (arg == "--truth-frame") {
      if (!value(&truth_frame) || (truth_frame != "enu" && truth_frame != "nwu")) {
        return usage("--truth-frame is enu or nwu");
      }
    } else if (arg == "--acc-columns") {
      if (!value(&acc_columns)) return usage("--acc-columns needs X,Y,Z");
    } else if (arg == "--mag-columns") {
      if (!value(&mag_columns)) return usage("--mag-columns needs X,Y,Z");
    } else if (arg == "--truth-quaternion") {
      if (!value(&truth_columns)) return usage("--truth-quaternion needs W,X,Y,Z");
    } else if (arg == "--max-accel-deviation") {
      if (!value(&text)) return usage("--max-accel-deviation needs a fraction");
      max_accel_deviation = std::atof(text.c_str());
    } else if (arg == "--gyro-columns") {
      if (!value(&gyro_columns)) return usage("--gyro-columns needs X,Y,Z");
    } else if (arg == "--max-rate") {
      if (!value(&text)) return usage("--max-rate needs rad/s");
      max_rate = std::atof(text.c_str());
    } else if (arg == "--max-pitch") {
      if (!value(&text)) return usage("--max-pitch needs degrees");
      max_pitch_deg = std::atof(text.c_str());
    } else if (arg == "--remove-mean-offset") {
      remove_offset = true;
    } else if (!arg.empty() && arg[0] == '-') {
      return usage(("unknown option " + arg).c_str());
    } else {
      positional.push_back(arg);
    }
  }
  if (positional.size() != 2) return usage("expected LOG and CAL.json");
  const std::string& log_path = positional[0];

  magcal::Calibration calibration;
  std::string error;
  if (!magcal::load_calibration(positional[1], &calibration, &error)) {
    std::fprintf(stderr, "%s: %s\n", positional[1].c_str(), error.c_str());
    return 1;
  }
  // The magnetometer through magcal's reader: formats, units, malformed lines.
  magcal::ReadOptions read_options;
  if (!mag_columns.empty()) read_options.columns = split(mag_columns, ',');
  magcal::Samples samples;
  const magcal::ReadReport report =
      magcal::read_samples(log_path, read_options, &samples);
  if (!report.ok()) {
    std::fprintf(stderr, "%s: %s\n", log_path.c_str(), report.message.c_str());
    return 1;
  }
  std::map<std::int64_t, std::vector<double>> acc_rows, truth_rows;
  if (!read_columns(log_path, split(acc_columns, ','), &acc_rows, &error)) {
    std::fprintf(stderr, "%s\n", error.c_str());
    return 1;
  }
  const bool have_truth =
      read_columns(log_path, split(truth_columns, ','), &truth_rows, &error);
  if (!have_truth) std::fprintf(stderr, "no ground truth: %s\n", error.c_str());
  std::map<std::int64_t, std::vector<double>> gyro_rows;
  const bool have_gyro =
      read_columns(log_path, split(gyro_columns, ','), &gyro_rows, &error);

  // Calibrate the whole log at once, in the magnetometer's own frame.
  const Eigen::Matrix3Xd calibrated = calibration.apply_batch(samples.raw);

  std::vector<double> accel_norms;
  for (const auto& row : acc_rows) {
    accel_norms.push_back(
        Eigen::Vector3d(row.second[0], row.second[1], row.second[2]).norm());
  }
  if (accel_norms.empty()) {
    std::fprintf(stderr, "%s: no accelerometer samples\n", log_path.c_str());
    return 1;
  }
  std::nth_element(accel_norms.begin(), accel_norms.begin() + accel_norms.size() / 2,
                   accel_norms.end());
  const double g = accel_norms[accel_norms.size() / 2];  // median |a|: units-free gravity

  std::vector<double> error_raw, error_calibrated;
  std::int64_t with_accel = 0, static_enough = 0, level_enough = 0;
  for (Eigen::Index i = 0; i < samples.raw.cols(); ++i) {
    const auto acc = acc_rows.find(samples.line_numbers[i]);
    if (acc == acc_rows.end()) continue;
    ++with_accel;
    const Eigen::Vector3d up(acc->second[0], acc->second[1], acc->second[2]);
    if (std::fabs(up.norm() / g - 1.0) > max_accel_deviation) continue;
    if (have_gyro) {
      const auto gyro = gyro_rows.find(samples.line_numbers[i]);
      if (gyro == gyro_rows.end() ||
          Eigen::Vector3d(gyro->second[0], gyro->second[1], gyro->second[2]).norm() >
              max_rate) {
        continue;
      }
    }
    ++static_enough;
    Eigen::Vector3d raw = samples.raw.col(i), cal = calibrated.col(i);
    if (mag_frame == "ak8963") {
      raw = ak8963_to_accel(raw);
      if (!calibration.alignment) cal = ak8963_to_accel(cal);
    }
    const double heading_raw = tilt_compensated_heading(raw, up, max_pitch_deg / kDeg);
    const double heading_cal = tilt_compensated_heading(cal, up, max_pitch_deg / kDeg);
    if (std::isnan(heading_cal)) continue;
    ++level_enough;
    if (!have_truth) continue;
    const auto truth = truth_rows.find(samples.line_numbers[i]);
    if (truth == truth_rows.end()) continue;
    const Eigen::Quaterniond q(truth->second[0], truth->second[1], truth->second[2],
                               truth->second[3]);
    const double heading_true = true_heading(q.normalized(), truth_frame == "enu");
    error_raw.push_back(wrap_pi(heading_raw - heading_true));
    error_calibrated.push_back(wrap_pi(heading_cal - heading_true));
  }

  std::printf("%s: %lld magnetometer samples (%s)\n", log_path.c_str(),
              static_cast<long long>(samples.raw.cols()), report.BriefReport().c_str());
  char rate_gate[48] = "";
  if (have_gyro)
    std::snprintf(rate_gate, sizeof(rate_gate), ", |gyro| <= %.3g rad/s", max_rate);
  std::printf(
      "  with accelerometer %lld; quasi-static (| |a|/g - 1 | <= %.3g, g = %.4g%s) %lld;"
      " pitch within %.0f deg %lld; with truth %zu\n",
      static_cast<long long>(with_accel), max_accel_deviation, g, rate_gate,
      static_cast<long long>(static_enough), max_pitch_deg,
      static_cast<long long>(level_enough), error_calibrated.size());
  const char* raw_frame = mag_frame == "ak8963" ? "AK8963, mapped to the accelerometer's"
                                                : "same as the accelerometer's";
  if (calibration.alignment) {
    std::printf(
        "  magnetometer frame: calibrated by the calibration's alignment R into the "
        "accelerometer's; raw: %s\n",
        raw_frame);
  } else {
    std::printf("  magnetometer frame: %s\n",
                mag_frame == "ak8963"
                    ? "AK8963, mapped to the accelerometer's after calibration"
                    : "same as the accelerometer's");
  }
  if (!have_truth || error_calibrated.empty()) return 0;
  std::printf("heading error against truth, degrees%s:\n",
              remove_offset ? " (after removing the mean offset)" : "");
  std::printf("  %-22s %8s %8s %8s %8s %12s\n", "", "RMS", "median", "p95", "max",
              "mean offset");
  const Stats raw = error_stats(error_raw, remove_offset);
  const Stats cal = error_stats(error_calibrated, remove_offset);
  for (const auto& [name, s] :
       {std::pair<const char*, Stats>{"raw (uncalibrated)", raw}, {"calibrated", cal}}) {
    std::printf("  %-22s %8.2f %8.2f %8.2f %8.2f %12.2f\n", name, s.rms, s.p50, s.p95,
                s.max, s.mean_offset);
  }
  return 0;
}
