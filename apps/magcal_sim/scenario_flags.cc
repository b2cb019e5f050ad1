#include "scenario_flags.h"

#include <Eigen/Geometry>

namespace magcal::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;

Eigen::Vector3d vector3(const std::vector<double>& values) {
  return Eigen::Vector3d(values[0], values[1], values[2]);
}

CLI::Option* add_vector(CLI::App* app, const std::string& name,
                        std::vector<double>* value, const std::string& help) {
  return app->add_option(name, *value, help)->expected(3)->delimiter(',');
}

}  // namespace

void add_scenario_flags(CLI::App* app, ScenarioFlags* flags, SimulationOptions* options) {
  auto* motion = app->add_option_group(
      "motion", "smooth-tumble, level-vehicle and the sensor's position");
  motion
      ->add_option("--angular-rate", options->angular_rate_rms_radps,
                   "smooth-tumble: RMS body rate, rad/s")
      ->check(CLI::Range(0.0, 1e3))
      ->capture_default_str();
  motion
      ->add_option("--angular-correlation", options->angular_rate_correlation_s,
                   "smooth-tumble: the body rate's correlation time, s")
      ->check(CLI::Range(1e-6, 1e6))
      ->capture_default_str();
  motion
      ->add_option("--speed", options->vehicle_speed_mps,
                   "level-vehicle: mean speed, m/s")
      ->check(CLI::Range(0.0, 1e3))
      ->capture_default_str();
  motion
      ->add_option("--turn-rate", options->vehicle_turn_rate_radps,
                   "level-vehicle: RMS yaw rate, rad/s")
      ->check(CLI::Range(0.0, 1e2))
      ->capture_default_str();
  add_vector(motion, "--lever-arm", &flags->lever_arm_m,
             "From the centre of rotation to the sensor, body frame, m: X,Y,Z "
             "(default 0.1,0.05,0.02)");
  motion
      ->add_option("--wander", options->wander_m,
                   "RMS per axis of the hand's slow wander, m")
      ->check(CLI::Range(0.0, 1e3))
      ->capture_default_str();

  auto* error =
      app->add_option_group("model error", "issue 12's scenarios, all off by default");
  error
      ->add_option("--gradient", options->gradient_spread,
                   "Spread of |f| over the sensor's positions (constant gradient), "
                   "fraction of the field, e.g. 0.02")
      ->check(CLI::Range(0.0, 0.5));
  error
      ->add_option("--disturbance", options->disturbance_rms,
                   "RMS of a time-correlated field disturbance, fraction of the field")
      ->check(CLI::Range(0.0, 0.5));
  error
      ->add_option("--disturbance-time", options->disturbance_correlation_s,
                   "Correlation time of the disturbance, s")
      ->check(CLI::Range(1e-6, 1e6))
      ->capture_default_str();
  error
      ->add_option("--dwell", options->dwell_fraction,
                   "Fraction of the samples held at a few attitudes, e.g. 0.7")
      ->check(CLI::Range(0.0, 0.99));
  error
      ->add_option("--dwell-attitudes", options->dwell_attitudes,
                   "How many attitudes --dwell holds")
      ->check(CLI::Range(1, 1000000))
      ->capture_default_str();
  add_vector(error, "--drift", &flags->offset_drift,
             "Offset drift over the log, uT: X,Y,Z (the truth is the mid-log offset)");

  auto* inertial =
      app->add_option_group("inertial", "accelerometer and gyroscope columns (issue 13)");
  inertial->add_flag(
      "--inertial", options->inertial,
      "Write acc_x_mps2.. and gyr_x_radps.. columns (implies --style full); with "
      "--pty, send each sample's $IMU line before its $MAG (protocol 3)");
  inertial
      ->add_option("--accel-noise", options->accel_noise_mps2,
                   "Accelerometer white noise per axis, m/s^2")
      ->check(CLI::Range(0.0, 1e3))
      ->capture_default_str();
  inertial
      ->add_option("--gyro-noise", options->gyro_noise_radps,
                   "Gyroscope white noise per axis, rad/s")
      ->check(CLI::Range(0.0, 1e3))
      ->capture_default_str();
  add_vector(inertial, "--gyro-bias", &flags->gyro_bias_radps,
             "Gyroscope bias, rad/s: X,Y,Z (default 0.02,-0.01,0.015)");
  add_vector(inertial, "--misalignment", &flags->misalignment_deg,
             "Rotation from the magnetometer's frame to the accelerometer's, "
             "angle-axis in degrees: X,Y,Z (default none)");
  inertial
      ->add_option("--mag-delay-ms", flags->mag_delay_ms,
                   "How much later than its time stamp (the accelerometer's and "
                   "gyroscope's time) the magnetometer samples, ms; negative: earlier. "
                   "Within +-1000, smooth-tumble and level-vehicle only")
      ->check(CLI::Range(-1000.0, 1000.0))
      ->capture_default_str();
}

void apply_scenario_flags(const ScenarioFlags& flags, SimulationOptions* options) {
  options->mag_delay_s = flags.mag_delay_ms / 1000.0;
  if (!flags.lever_arm_m.empty()) options->lever_arm_m = vector3(flags.lever_arm_m);
  if (!flags.offset_drift.empty()) options->offset_drift = vector3(flags.offset_drift);
  if (!flags.gyro_bias_radps.empty()) {
    options->gyro_bias_radps = vector3(flags.gyro_bias_radps);
  }
  if (!flags.misalignment_deg.empty()) {
    const Eigen::Vector3d rotation = vector3(flags.misalignment_deg) * (kPi / 180.0);
    const double angle = rotation.norm();
    options->body_R_mag =
        angle > 0.0 ? Eigen::AngleAxisd(angle, rotation / angle).toRotationMatrix()
                    : Eigen::Matrix3d::Identity();
  }
}

void write_scenario_comments(std::FILE* out, const SimulationOptions& options,
                             const Simulation& simulation) {
  const SimulationOptions defaults;
  if (options.gradient_spread > 0.0) {
    std::fprintf(out, "# scenario gradient_spread %g\n", options.gradient_spread);
    for (int r = 0; r < 3; ++r) {
      const auto& g = simulation.field_gradient;
      std::fprintf(out, "# truth field_gradient_uT_per_m_row%d %.9g %.9g %.9g\n", r,
                   g(r, 0), g(r, 1), g(r, 2));
    }
  }
  if (options.disturbance_rms > 0.0) {
    std::fprintf(out, "# scenario disturbance_rms %g disturbance_correlation_s %g\n",
                 options.disturbance_rms, options.disturbance_correlation_s);
  }
  if (options.dwell_fraction > 0.0) {
    std::fprintf(out, "# scenario dwell_fraction %g dwell_attitudes %d\n",
                 options.dwell_fraction, options.dwell_attitudes);
  }
  if (!options.offset_drift.isZero(0.0)) {
    std::fprintf(out, "# scenario offset_drift_uT %.6f %.6f %.6f\n",
                 options.offset_drift.x(), options.offset_drift.y(),
                 options.offset_drift.z());
  }
  if (options.inertial || options.body_R_mag != defaults.body_R_mag) {
    for (int r = 0; r < 3; ++r) {
      const auto& m = options.body_R_mag;
      std::fprintf(out, "# truth body_R_mag_row%d %.9f %.9f %.9f\n", r, m(r, 0), m(r, 1),
                   m(r, 2));
    }
  }
  if (options.mag_delay_s != 0.0) {
    std::fprintf(out, "# truth mag_delay_s %.9g\n", options.mag_delay_s);
  }
  if (options.inertial) {
    std::fprintf(out, "# truth gyro_bias_radps %.6f %.6f %.6f\n",
                 options.gyro_bias_radps.x(), options.gyro_bias_radps.y(),
                 options.gyro_bias_radps.z());
  }
}

}  // namespace magcal::sim
