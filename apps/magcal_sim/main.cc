// magcal_sim: synthetic magnetometer logs with known truth.
//
//   magcal_sim -o sample.csv                      thesis-like MPU-9250 sample, 14326
//   lines magcal_sim --trajectory upper-hemisphere --samples 2000 --seed 7 -o hemi.csv
//
// Exit codes: 0 written; 1 the output could not be written; 3 bad usage.
#include <CLI/CLI.hpp>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "magcal/simulate.h"
#include "magcal/version.h"

namespace {

constexpr int kExitOk = 0;
constexpr int kExitOutputError = 1;
constexpr int kExitUsage = 3;

constexpr double kPi = 3.14159265358979323846;

struct Flags {
  std::string output = "-";
  bool force = false;
  std::string trajectory = "figure-eight";
  std::string style = "thesis";
  std::vector<double> offset;
  std::vector<double> semi_axes;
  std::vector<double> rotation_deg;
  double field = 0.0;
};

// Writes the samples as CSV. "thesis" style is the thesis logger's MagX,MagY,MagZ lines;
// "full" adds a time column, units in the header, and the truth as '#' comments.
bool write_csv(std::FILE* out, const magcal::Simulation& simulation,
               const std::string& style) {
  if (style == "full") {
    const magcal::Calibration& truth = simulation.truth;
    std::fprintf(out, "# magcal_sim %s: h = W (m - b)\n", MAGCAL_VERSION_STRING);
    std::fprintf(out, "# truth offset_uT %.6f %.6f %.6f\n", truth.offset.x(),
                 truth.offset.y(), truth.offset.z());
    for (int r = 0; r < 3; ++r) {
      std::fprintf(out, "# truth soft_iron_row%d %.9f %.9f %.9f\n", r,
                   truth.soft_iron(r, 0), truth.soft_iron(r, 1), truth.soft_iron(r, 2));
    }
    std::fprintf(out, "# truth field_strength_uT %.6f\n", truth.field_strength);
    std::fprintf(out, "t_s,mag_x_uT,mag_y_uT,mag_z_uT,outlier\n");
    for (Eigen::Index i = 0; i < simulation.raw.cols(); ++i) {
      std::fprintf(out, "%.4f,%.4f,%.4f,%.4f,%d\n",
                   simulation.time_s[static_cast<size_t>(i)], simulation.raw(0, i),
                   simulation.raw(1, i), simulation.raw(2, i),
                   simulation.outlier[static_cast<size_t>(i)] ? 1 : 0);
    }
  } else {
    // Two decimals (0.01 uT), as the thesis's device printed them.
    std::fprintf(out, "MagX,MagY,MagZ\n");
    for (Eigen::Index i = 0; i < simulation.raw.cols(); ++i) {
      std::fprintf(out, "%.2f,%.2f,%.2f\n", simulation.raw(0, i), simulation.raw(1, i),
                   simulation.raw(2, i));
    }
  }
  return std::ferror(out) == 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"magcal_sim: synthetic magnetometer data with known truth"};
  app.set_version_flag("--version", std::string("magcal_sim ") + MAGCAL_VERSION_STRING);

  Flags flags;
  magcal::SimulationOptions options;
  options.truth = magcal::thesis_truth();

  app.add_option("-o,--output", flags.output, "Output CSV file, '-' for stdout")
      ->capture_default_str();
  app.add_flag("--force", flags.force, "Overwrite an existing output file");
  app.add_option("--style", flags.style,
                 "thesis: MagX,MagY,MagZ lines; full: time, uT units, truth as comments")
      ->check(CLI::IsMember({"thesis", "full"}))
      ->capture_default_str();
  app.add_option("--trajectory", flags.trajectory,
                 "tumble, figure-eight, yaw-only, upper-hemisphere or cap")
      ->check(CLI::IsMember(
          {"tumble", "figure-eight", "yaw-only", "upper-hemisphere", "cap"}))
      ->capture_default_str();
  app.add_option("-n,--samples", options.samples, "Number of samples")
      ->check(CLI::Range(std::int64_t{1}, std::int64_t{100000000}))
      ->capture_default_str();
  app.add_option("--seed", options.seed, "Random seed")->capture_default_str();
  app.add_option("--noise", options.noise_sigma, "White noise sigma per axis, uT")
      ->check(CLI::Range(0.0, 1e6))
      ->capture_default_str();
  app.add_option("--quantisation", options.quantisation,
                 "Quantisation step, uT (AK8963 16-bit: 0.15); 0 for none")
      ->check(CLI::Range(0.0, 1e6))
      ->capture_default_str();
  app.add_option("--inclination", options.inclination_deg,
                 "Field inclination below the horizon, degrees")
      ->check(CLI::Range(-90.0, 90.0))
      ->capture_default_str();
  app.add_option("--max-tilt", options.max_tilt_deg, "Tilt limit of yaw-only, degrees")
      ->check(CLI::Range(0.0, 90.0))
      ->capture_default_str();
  app.add_option("--cap", options.cap_half_angle_deg,
                 "Half-angle of the cap trajectory, degrees")
      ->check(CLI::Range(0.0, 180.0))
      ->capture_default_str();
  app.add_option("--outliers", options.outlier_fraction,
                 "Fraction of samples in outlier bursts")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  app.add_option("--burst", options.outlier_burst_length, "Outlier burst length, samples")
      ->check(CLI::Range(1, 1000000))
      ->capture_default_str();
  app.add_option("--outlier-size", options.outlier_magnitude,
                 "Outlier disturbance, in units of the mean raw radius")
      ->check(CLI::Range(0.0, 1e3))
      ->capture_default_str();
  app.add_option("--rate", options.rate_hz, "Sample rate for the time column, Hz")
      ->check(CLI::Range(1e-3, 1e7))
      ->capture_default_str();
  auto* offset = app.add_option("--offset", flags.offset, "Hard-iron offset b, uT: X,Y,Z")
                     ->expected(3)
                     ->delimiter(',');
  auto* axes = app.add_option("--semi-axes", flags.semi_axes,
                              "Ellipsoid semi-axes over the field: A,B,C (all > 0)")
                   ->expected(3)
                   ->delimiter(',')
                   ->check(CLI::PositiveNumber);
  auto* rotation = app.add_option("--rotation", flags.rotation_deg,
                                  "Soft-iron axis rotation, angle-axis in degrees: X,Y,Z")
                       ->expected(3)
                       ->delimiter(',');
  auto* field = app.add_option("--field", flags.field, "Field strength |h|, uT")
                    ->check(CLI::PositiveNumber);
  // A custom truth needs all four; without any of them the thesis truth is used.
  offset->needs(axes)->needs(rotation)->needs(field);
  axes->needs(offset);
  rotation->needs(offset);
  field->needs(offset);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& error) {
    const int code = app.exit(error);
    return code == 0 ? kExitOk : kExitUsage;
  }

  magcal::parse_trajectory(flags.trajectory, &options.trajectory);
  if (!flags.offset.empty()) {
    options.truth = magcal::make_distortion(
        Eigen::Vector3d(flags.offset[0], flags.offset[1], flags.offset[2]),
        Eigen::Vector3d(flags.semi_axes[0], flags.semi_axes[1], flags.semi_axes[2]),
        Eigen::Vector3d(flags.rotation_deg[0], flags.rotation_deg[1],
                        flags.rotation_deg[2]) *
            (kPi / 180.0),
        flags.field);
    options.truth.raw_units = "uT";
    options.truth.field_units = "uT";
  }

  const magcal::Simulation simulation = magcal::simulate(options);

  std::FILE* out = stdout;
  if (flags.output != "-") {
    // "x": fail rather than overwrite something a user recorded.
    out = std::fopen(flags.output.c_str(), flags.force ? "w" : "wx");
    if (out == nullptr) {
      const int error = errno;
      if (error == EEXIST) {
        std::fprintf(stderr, "magcal_sim: %s exists; use --force to overwrite it\n",
                     flags.output.c_str());
      } else {
        std::fprintf(stderr, "magcal_sim: cannot write %s: %s\n", flags.output.c_str(),
                     std::strerror(error));
      }
      return kExitOutputError;
    }
  }
  const bool written = write_csv(out, simulation, flags.style);
  const bool closed = out == stdout ? std::fflush(out) == 0 : std::fclose(out) == 0;
  if (!written || !closed) {
    std::fprintf(stderr, "magcal_sim: writing %s failed\n", flags.output.c_str());
    return kExitOutputError;
  }
  return kExitOk;
}
