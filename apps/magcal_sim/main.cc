// magcal_sim: synthetic magnetometer logs with known truth.
//
//   magcal_sim -o sample.csv                      thesis-like MPU-9250 sample, 14326
//   lines magcal_sim --trajectory upper-hemisphere --samples 2000 --seed 7 -o hemi.csv
//   magcal_sim --pty --fault-rate 0.01            a simulated device on a pty
//                                                 (pty_device.h; keys inject faults)
//
// Exit codes (the apps' one table, docs/exit_codes.md): 0 written (or, with --pty,
// streamed until the end or a signal); 3 bad usage; 5 the output (or the --record file)
// exists without --force or could not be written, or the pty could not be set up.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <optional>
#include <string>
#include <vector>

#include "cli.h"
#include "magcal/simulate.h"
#include "magcal/version.h"
#include "output_file.h"
#include "pty_device.h"
#include "scenario_flags.h"

namespace {

using magcal_apps::fail;
using magcal_apps::kExitOk;
using magcal_apps::kExitOutput;
using magcal_apps::usage_error;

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
  // --pty mode
  bool pty = false;
  std::string protocol = "framed";
  std::vector<std::string> faults;
  double fault_rate = 0.0;
  bool no_wait = false;
  bool stay_open = false;
  bool drop_when_full = false;
  std::string record;
  std::uint32_t first_seq = 0;
};

// Writes the samples as CSV. "thesis" style is the thesis logger's MagX,MagY,MagZ lines;
// "full" adds a time column, units in the header, the truth as '#' comments and, with
// --inertial, the accelerometer and gyroscope columns.
bool write_csv(std::FILE* out, const magcal::SimulationOptions& options,
               const magcal::Simulation& simulation, const std::string& style) {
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
    magcal::sim::write_scenario_comments(out, options, simulation);
    const bool inertial = simulation.accel_mps2.cols() == simulation.raw.cols();
    std::fprintf(out, "t_s,mag_x_uT,mag_y_uT,mag_z_uT,%soutlier\n",
                 inertial ? "acc_x_mps2,acc_y_mps2,acc_z_mps2,gyr_x_radps,gyr_y_radps,"
                            "gyr_z_radps,"
                          : "");
    for (Eigen::Index i = 0; i < simulation.raw.cols(); ++i) {
      std::fprintf(out, "%.4f,%.4f,%.4f,%.4f,", simulation.time_s[static_cast<size_t>(i)],
                   simulation.raw(0, i), simulation.raw(1, i), simulation.raw(2, i));
      if (inertial) {
        const auto& a = simulation.accel_mps2;
        const auto& g = simulation.gyro_radps;
        std::fprintf(out, "%.4f,%.4f,%.4f,%.5f,%.5f,%.5f,", a(0, i), a(1, i), a(2, i),
                     g(0, i), g(1, i), g(2, i));
      }
      std::fprintf(out, "%d\n", simulation.outlier[static_cast<size_t>(i)] ? 1 : 0);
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

// --pty: the simulated device (pty_device.h). Returns the exit code.
int run_pty(const Flags& flags, const magcal::SimulationOptions& simulation,
            bool samples_given) {
  magcal::sim::PtyOptions options;
  options.simulation = simulation;
  options.rate_hz = simulation.rate_hz;
  options.samples = samples_given ? simulation.samples : 0;
  options.protocol = flags.protocol == "plain" ? magcal::sim::LineProtocol::kPlain
                                               : magcal::sim::LineProtocol::kFramed;
  options.fault_rate = flags.fault_rate;
  options.wait_for_reader = !flags.no_wait;
  options.hang_up_at_end = !flags.stay_open;
  options.drop_when_full = flags.drop_when_full;
  options.record_path = flags.record;
  options.force = flags.force;
  options.first_seq = flags.first_seq;
  for (const std::string& text : flags.faults) {
    magcal::sim::ScheduledFault fault;
    std::string error;
    if (!magcal::sim::parse_scheduled_fault(text, &fault, &error)) {
      return usage_error(error);
    }
    options.faults.push_back(fault);
  }
  if (flags.output != "-") {
    return usage_error("--pty streams to the pty; use --record to keep a copy");
  }
  if (simulation.inertial && options.protocol == magcal::sim::LineProtocol::kPlain) {
    return usage_error(
        "--inertial with --pty sends $IMU lines, which pair with framed lines by seq: "
        "drop --protocol plain");
  }
  magcal::sim::PtyReport report;
  std::string error;
  if (magcal::sim::run_pty_device(options, stdout, &report, &error) != 0) {
    return fail(kExitOutput, error);
  }
  std::string faults;
  for (int k = 0; k < static_cast<int>(magcal::sim::FaultKind::kCount); ++k) {
    if (report.faults[static_cast<size_t>(k)] == 0) continue;
    faults +=
        (faults.empty() ? "" : ", ") +
        std::string(magcal::sim::to_string(static_cast<magcal::sim::FaultKind>(k))) +
        " " + std::to_string(report.faults[static_cast<size_t>(k)]);
  }
  std::fprintf(stderr,
               "magcal_sim: sent %lld samples in %.1f s; faults: %s; dropped (reader too "
               "slow) %lld, waited for the reader %lld times (longest %.3f s); %s\n",
               static_cast<long long>(report.samples_sent), report.elapsed_s,
               faults.empty() ? "none" : faults.c_str(),
               static_cast<long long>(report.writes.dropped_full),
               static_cast<long long>(report.writes.waits_full),
               report.writes.longest_wait_s, report.message.c_str());
  return kExitOk;
}

// The file mode: the whole simulation as CSV on stdout or, atomically, in the -o file.
int write_file(const Flags& flags, const magcal::SimulationOptions& options) {
  std::string error;
  const bool to_stdout = flags.output == "-";
  // Checked before simulating: never overwrite something a user recorded.
  if (!to_stdout && !magcal_apps::check_new_output(flags.output, flags.force, &error)) {
    return fail(kExitOutput, error);
  }
  const magcal::Simulation simulation = magcal::simulate(options);
  if (to_stdout) {
    const bool written = write_csv(stdout, options, simulation, flags.style);
    if (!written || std::fflush(stdout) != 0) {
      return fail(kExitOutput, "writing <stdout> failed");
    }
    return kExitOk;
  }
  magcal_apps::AtomicFile file;
  if (!file.open(flags.output, &error)) return fail(kExitOutput, error);
  write_csv(file.stream(), options, simulation, flags.style);
  if (!file.finish(&error) || !file.publish(flags.force, &error)) {
    return fail(kExitOutput, error);
  }
  return kExitOk;
}

// The simulation's flags: trajectory, noise, outliers, rate.
void add_simulation_flags(CLI::App* app, Flags* flags,
                          magcal::SimulationOptions* options) {
  app->add_option("-o,--output", flags->output, "Output CSV file, '-' for stdout")
      ->capture_default_str();
  app->add_flag("--force", flags->force, "Overwrite an existing output file");
  app->add_option("--style", flags->style,
                  "thesis: MagX,MagY,MagZ lines; full: time, uT units, truth as comments")
      ->check(CLI::IsMember({"thesis", "full"}))
      ->capture_default_str();
  app->add_option(
         "--trajectory", flags->trajectory,
         "tumble, figure-eight, yaw-only, upper-hemisphere, cap, smooth-tumble or "
         "level-vehicle")
      ->check(CLI::IsMember({"tumble", "figure-eight", "yaw-only", "upper-hemisphere",
                             "cap", "smooth-tumble", "level-vehicle"}))
      ->capture_default_str();
  app->add_option("-n,--samples", options->samples, "Number of samples")
      ->check(CLI::Range(std::int64_t{1}, std::int64_t{100000000}))
      ->capture_default_str();
  app->add_option("--seed", options->seed, "Random seed")->capture_default_str();
  app->add_option("--noise", options->noise_sigma, "White noise sigma per axis, uT")
      ->check(CLI::Range(0.0, 1e6))
      ->capture_default_str();
  app->add_option("--quantisation", options->quantisation,
                  "Quantisation step, uT (AK8963 16-bit: 0.15); 0 for none")
      ->check(CLI::Range(0.0, 1e6))
      ->capture_default_str();
  app->add_option("--inclination", options->inclination_deg,
                  "Field inclination below the horizon, degrees")
      ->check(CLI::Range(-90.0, 90.0))
      ->capture_default_str();
  app->add_option("--max-tilt", options->max_tilt_deg,
                  "Tilt limit of yaw-only and level-vehicle, degrees")
      ->check(CLI::Range(0.0, 90.0))
      ->capture_default_str();
  app->add_option("--cap", options->cap_half_angle_deg,
                  "Half-angle of the cap trajectory, degrees")
      ->check(CLI::Range(0.0, 180.0))
      ->capture_default_str();
  app->add_option("--outliers", options->outlier_fraction,
                  "Fraction of samples in outlier bursts")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  app->add_option("--burst", options->outlier_burst_length,
                  "Outlier burst length, samples")
      ->check(CLI::Range(1, 1000000))
      ->capture_default_str();
  app->add_option("--outlier-size", options->outlier_magnitude,
                  "Outlier disturbance, in units of the mean raw radius")
      ->check(CLI::Range(0.0, 1e3))
      ->capture_default_str();
  app->add_option("--rate", options->rate_hz, "Sample rate for the time column, Hz")
      ->check(CLI::Range(1e-3, 1e7))
      ->capture_default_str();
}

// A custom truth: all four of --offset, --semi-axes, --rotation and --field, or none
// (the thesis truth).
void add_truth_flags(CLI::App* app, Flags* flags) {
  auto* offset =
      app->add_option("--offset", flags->offset, "Hard-iron offset b, uT: X,Y,Z")
          ->expected(3)
          ->delimiter(',');
  auto* axes = app->add_option("--semi-axes", flags->semi_axes,
                               "Ellipsoid semi-axes over the field: A,B,C (all > 0)")
                   ->expected(3)
                   ->delimiter(',')
                   ->check(CLI::PositiveNumber);
  auto* rotation =
      app->add_option("--rotation", flags->rotation_deg,
                      "Soft-iron axis rotation, angle-axis in degrees: X,Y,Z")
          ->expected(3)
          ->delimiter(',');
  auto* field = app->add_option("--field", flags->field, "Field strength |h|, uT")
                    ->check(CLI::PositiveNumber);
  offset->needs(axes)->needs(rotation)->needs(field);
  axes->needs(offset);
  rotation->needs(offset);
  field->needs(offset);
}

void add_pty_flags(CLI::App* app, Flags* flags) {
  auto* pty =
      app->add_option_group("simulated device", "--pty: stream on a pseudo-terminal");
  pty->add_flag(
      "--pty", flags->pty,
      "Open a pseudo-terminal, print its path, stream samples at --rate (keys: g "
      "garbage, l long, c checksum, d drop, p partial, v bad value, m message, h "
      "hang up, q quit); the device answers the on-device calibration's commands "
      "s, e, z, g sent on the pty (docs/protocol.md)");
  pty->add_option("--protocol", flags->protocol,
                  "plain: x,y,z; framed: $MAG,seq,x,y,z*HH (with --inertial, each after "
                  "its $IMU,seq,ax,ay,az,gx,gy,gz*HH)")
      ->check(CLI::IsMember({"plain", "framed"}))
      ->capture_default_str();
  pty->add_option(
      "--fault", flags->faults,
      "KIND@INDEX[:COUNT]: inject before sample INDEX (garbage, long, checksum, "
      "drop, partial, value, message, hangup); repeatable");
  pty->add_option("--fault-rate", flags->fault_rate,
                  "Probability per sample of a random fault")
      ->check(CLI::Range(0.0, 1.0));
  pty->add_flag("--no-wait", flags->no_wait,
                "Stream at once, not when a reader opens the pty");
  pty->add_flag("--stay-open", flags->stay_open,
                "After the last sample stay open (idle) instead of hanging up");
  pty->add_flag("--drop-when-full", flags->drop_when_full,
                "Drop lines the reader is too slow to take (else wait for it)");
  pty->add_option("--record", flags->record,
                  "CSV seq,x,y,z of every sample line sent intact, values as sent");
  pty->add_option("--seq-start", flags->first_seq, "First framed sequence number");
}

// The truth and trajectory the flags name, into *options.
void apply_truth_flags(const Flags& flags, magcal::SimulationOptions* options) {
  magcal::parse_trajectory(flags.trajectory, &options->trajectory);
  if (flags.offset.empty()) return;
  options->truth = magcal::make_distortion(
      Eigen::Vector3d(flags.offset[0], flags.offset[1], flags.offset[2]),
      Eigen::Vector3d(flags.semi_axes[0], flags.semi_axes[1], flags.semi_axes[2]),
      Eigen::Vector3d(flags.rotation_deg[0], flags.rotation_deg[1],
                      flags.rotation_deg[2]) *
          (kPi / 180.0),
      flags.field);
  options->truth.raw_units = "uT";
  options->truth.field_units = "uT";
}

}  // namespace

int main(int argc, char** argv) {
  magcal_apps::set_program_name("magcal_sim");
  Flags flags;
  magcal::SimulationOptions options;
  options.truth = magcal::thesis_truth();
  CLI::App app{
      "magcal_sim: synthetic magnetometer data with known truth.\n"
      "Exit codes (docs/exit_codes.md): 0 written or streamed; 3 bad usage; 5 the "
      "output cannot be written or the pty set up."};
  app.set_version_flag("--version", std::string("magcal_sim ") + MAGCAL_VERSION_STRING);
  add_simulation_flags(&app, &flags, &options);
  add_truth_flags(&app, &flags);
  add_pty_flags(&app, &flags);
  magcal::sim::ScenarioFlags scenario;
  magcal::sim::add_scenario_flags(&app, &scenario, &options);
  if (const auto code = magcal_apps::parse_command_line(&app, argc, argv)) return *code;
  apply_truth_flags(flags, &options);
  magcal::sim::apply_scenario_flags(scenario, &options);
  if (std::string error; !options.Validate(&error)) return usage_error(error);
  if (options.inertial && !flags.pty) {
    if (app.count("--style") > 0 && flags.style != "full") {
      return usage_error("--inertial writes its columns in --style full");
    }
    flags.style = "full";
  }
  if (flags.pty) return run_pty(flags, options, app.count("--samples") > 0);
  return write_file(flags, options);
}
