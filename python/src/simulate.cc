// magcal.simulate(): the synthetic logs of magcal_sim (simulate.h), with the truth.
#include "magcal/simulate.h"

#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <cmath>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "arrays.h"
#include "bindings.h"

namespace magcal_python {
namespace {

using magcal::Simulation;
using magcal::SimulationOptions;

constexpr double kPi = 3.14159265358979323846;

constexpr const char* kSimulateDoc =
    R"(Draws a synthetic magnetometer log with known truth, as magcal_sim does.

samples             number of samples (magcal_sim -n)
trajectory          tumble, figure-eight (default, as magcal_sim), yaw-only,
                    upper-hemisphere, cap, smooth-tumble or level-vehicle
truth               the Calibration to simulate; default: the bundled sample's
                    (thesis_truth()); raw = W^-1 h + b + noise, quantised
seed                random seed
noise_sigma         white noise per axis, raw units
quantisation        quantisation step, raw units; 0 for none
inclination_deg     field inclination below the horizon, degrees
max_tilt_deg        tilt limit of yaw-only and level-vehicle (pitch, roll), degrees
cap_half_angle_deg  half-angle of the cap trajectory, degrees
outlier_fraction    fraction of samples in outlier bursts
outlier_burst_length  burst length, samples
outlier_magnitude   outlier disturbance, in units of |h|
rate_hz             sample rate of time_s, Hz

Smooth motion and the sensor's position p = R lever_arm_m + path:
angular_rate_rms_radps, angular_rate_correlation_s
                    smooth-tumble's RMS body rate (rad/s) and its correlation time (s)
vehicle_speed_mps, vehicle_turn_rate_radps
                    level-vehicle's mean speed (m/s) and RMS yaw rate (rad/s)
lever_arm_m         (3,) centre of rotation to sensor, body frame, m
wander_m, wander_correlation_s
                    the hand's slow wander: RMS per axis (m), correlation time (s)
Model error (issue 12), each off by default:
gradient_spread     |f| spread over the sensor's positions (a constant symmetric,
                    traceless gradient), fraction of the field, e.g. 0.02
disturbance_rms, disturbance_correlation_s
                    a first-order world-field disturbance: RMS |d| as a fraction of the
                    field, correlation time (s)
dwell_fraction, dwell_attitudes
                    that fraction of the samples held at that many attitudes
offset_drift        (3,) raw units: b(t) = b + (t/T - 1/2) drift (truth: mid-log b)
Accelerometer and gyroscope (issue 13):
inertial            simulate them (.accel_mps2, .gyro_radps); not with figure-eight
gravity_mps2, accel_noise_mps2, gyro_noise_radps, gyro_bias_radps (3,)
body_R_mag          (3, 3) rotation from the magnetometer's frame to the body
                    (accelerometer) frame; None: identity
mag_delay_s         the magnetometer samples this much later than its time stamp,
                    s, in (-1, 1): its sample i is the field at t_i + mag_delay_s (the
                    accelerometer and gyroscope stay at t_i); smooth-tumble and
                    level-vehicle only

Returns a Simulation: .raw (N, 3), .directions, .time_s, .outlier, .dwell,
.orientations, .mag_orientations, .positions_m, .field_world, .field_gradient,
.body_R_mag, .mag_delay_s, .accel_mps2, .gyro_radps and .truth (docs/magcal_sim.md;
include/magcal/simulate.h states the model). magcal_sim -o sample.csv writes raw with two decimals ("%.2f"), which is
examples/data/mpu9250_sample.csv. A bad argument raises ValueError naming it.)";

// The keywords of simulate() beyond magcal_sim's original flags.
struct Scenario {
  double angular_rate_rms_radps, angular_rate_correlation_s, vehicle_speed_mps,
      vehicle_turn_rate_radps;
  py::object lever_arm_m;
  double wander_m, wander_correlation_s, gradient_spread, disturbance_rms,
      disturbance_correlation_s, dwell_fraction;
  int dwell_attitudes;
  py::object offset_drift;
  bool inertial;
  double gravity_mps2, accel_noise_mps2, gyro_noise_radps;
  py::object gyro_bias_radps, body_R_mag;
  double mag_delay_s;
};

void apply_scenario(const Scenario& s, SimulationOptions* options) {
  options->angular_rate_rms_radps = s.angular_rate_rms_radps;
  options->angular_rate_correlation_s = s.angular_rate_correlation_s;
  options->vehicle_speed_mps = s.vehicle_speed_mps;
  options->vehicle_turn_rate_radps = s.vehicle_turn_rate_radps;
  options->lever_arm_m = vector3_from(s.lever_arm_m, "lever_arm_m");
  options->wander_m = s.wander_m;
  options->wander_correlation_s = s.wander_correlation_s;
  options->gradient_spread = s.gradient_spread;
  options->disturbance_rms = s.disturbance_rms;
  options->disturbance_correlation_s = s.disturbance_correlation_s;
  options->dwell_fraction = s.dwell_fraction;
  options->dwell_attitudes = s.dwell_attitudes;
  options->offset_drift = vector3_from(s.offset_drift, "offset_drift");
  options->inertial = s.inertial;
  options->gravity_mps2 = s.gravity_mps2;
  options->accel_noise_mps2 = s.accel_noise_mps2;
  options->gyro_noise_radps = s.gyro_noise_radps;
  options->gyro_bias_radps = vector3_from(s.gyro_bias_radps, "gyro_bias_radps");
  if (!s.body_R_mag.is_none()) {
    options->body_R_mag = matrix3_from(s.body_R_mag, "body_R_mag");
  }
  options->mag_delay_s = s.mag_delay_s;
}

// (N, 4) quaternions (w, x, y, z).
py::array_t<double> quaternion_rows(const std::vector<Eigen::Quaterniond>& quaternions) {
  py::array_t<double> out({static_cast<py::ssize_t>(quaternions.size()), py::ssize_t{4}});
  for (std::size_t i = 0; i < quaternions.size(); ++i) {
    const Eigen::Quaterniond& q = quaternions[i];
    out.mutable_at(i, 0) = q.w();
    out.mutable_at(i, 1) = q.x();
    out.mutable_at(i, 2) = q.y();
    out.mutable_at(i, 3) = q.z();
  }
  return out;
}

std::shared_ptr<Simulation> simulate(std::int64_t samples, const std::string& trajectory,
                                     std::optional<magcal::Calibration> truth,
                                     std::uint64_t seed, double noise_sigma,
                                     double quantisation, double inclination_deg,
                                     double max_tilt_deg, double cap_half_angle_deg,
                                     double outlier_fraction, int outlier_burst_length,
                                     double outlier_magnitude, double rate_hz,
                                     const Scenario& scenario) {
  SimulationOptions options;
  if (!magcal::parse_trajectory(trajectory, &options.trajectory)) {
    throw py::value_error(
        "trajectory: unknown trajectory '" + trajectory +
        "' (tumble, figure-eight, yaw-only, upper-hemisphere, cap, smooth-tumble or "
        "level-vehicle)");
  }
  // magcal_sim's -n range; the library allows no samples at all.
  if (!(samples >= 1 && samples <= 100000000)) {
    throw py::value_error("samples must be in [1, 1e+08], got " +
                          std::to_string(samples));
  }
  options.truth = truth ? *truth : magcal::thesis_truth();
  options.samples = samples;
  options.seed = seed;
  options.noise_sigma = noise_sigma;
  options.quantisation = quantisation;
  options.inclination_deg = inclination_deg;
  options.max_tilt_deg = max_tilt_deg;
  options.cap_half_angle_deg = cap_half_angle_deg;
  options.outlier_fraction = outlier_fraction;
  options.outlier_burst_length = outlier_burst_length;
  options.outlier_magnitude = outlier_magnitude;
  options.rate_hz = rate_hz;
  apply_scenario(scenario, &options);
  if (std::string why; !options.Validate(&why)) throw py::value_error(why);
  py::gil_scoped_release release;
  return std::make_shared<Simulation>(magcal::simulate(options));
}

magcal::Calibration make_distortion(const py::object& offset, const py::object& semi_axes,
                                    double field_strength, const py::object& rotation_deg,
                                    const std::string& units) {
  const Eigen::Vector3d axes = vector3_from(semi_axes, "semi_axes");
  if (!(axes.minCoeff() > 0.0)) throw py::value_error("semi_axes must be positive");
  if (!(field_strength > 0.0) || !std::isfinite(field_strength)) {
    throw py::value_error("field_strength must be a positive finite number");
  }
  magcal::Calibration c = magcal::make_distortion(
      vector3_from(offset, "offset"), axes,
      vector3_from(rotation_deg, "rotation_deg") * (kPi / 180.0), field_strength);
  c.raw_units = units;
  c.field_units = units;
  std::string why;
  if (!c.Validate(&why)) throw py::value_error("invalid distortion: " + why);
  return c;
}

}  // namespace

void bind_simulate(py::module_& m) {
  py::class_<Simulation, std::shared_ptr<Simulation>>(
      m, "Simulation", "A synthetic log from magcal.simulate(), with its truth.")
      .def_property_readonly(
          "raw",
          [](py::object self) { return rows_view(self.cast<Simulation&>().raw, self); },
          "(N, 3) raw samples, raw units")
      .def_property_readonly(
          "directions",
          [](py::object self) {
            return rows_view(self.cast<Simulation&>().directions, self);
          },
          "(N, 3) true unit directions of h, the magnetometer's frame")
      .def_property_readonly(
          "time_s",
          [](py::object self) {
            return vector_view(self.cast<Simulation&>().time_s, self);
          },
          "(N,) sample times (the stamps; see mag_delay_s), seconds")
      .def_property_readonly(
          "outlier",
          [](const Simulation& s) {
            py::array_t<bool> out(static_cast<py::ssize_t>(s.outlier.size()));
            for (std::size_t i = 0; i < s.outlier.size(); ++i)
              out.mutable_at(i) = s.outlier[i];
            return out;
          },
          "(N,) bool: the sample is part of an outlier burst")
      .def_property_readonly(
          "orientations",
          [](const Simulation& s) { return quaternion_rows(s.orientations); },
          "(N, 4) body-to-world quaternions (w, x, y, z) at the stamps, the "
          "accelerometer's and gyroscope's; world x north, y west, z up")
      .def_property_readonly(
          "mag_orientations",
          [](const Simulation& s) { return quaternion_rows(s.mag_orientations); },
          "(N, 4) body-to-world quaternions (w, x, y, z) at the magnetometer's sample "
          "times t_i + mag_delay_s (the orientations when it is 0)")
      .def_property_readonly(
          "dwell",
          [](const Simulation& s) {
            py::array_t<bool> out(static_cast<py::ssize_t>(s.dwell.size()));
            for (std::size_t i = 0; i < s.dwell.size(); ++i)
              out.mutable_at(i) = s.dwell[i];
            return out;
          },
          "(N,) bool: the attitude is held from the sample before (dwell_fraction)")
      .def_property_readonly(
          "positions_m",
          [](py::object self) {
            return rows_view(self.cast<Simulation&>().positions_m, self);
          },
          "(N, 3) sensor positions at the stamps, world frame, m")
      .def_property_readonly(
          "field_world",
          [](py::object self) {
            return rows_view(self.cast<Simulation&>().field_world, self);
          },
          "(N, 3) true field at the sensor at the magnetometer's sample times, world "
          "frame, field units: f0 + G (p - p_mean) + d(t); h = body_R_mag^T R^T f, R "
          "from mag_orientations")
      .def_property_readonly(
          "field_gradient",
          [](const Simulation& s) {
            return read_only(py::array(py::cast(s.field_gradient)));
          },
          "(3, 3) G, world frame, field units per m (zero unless gradient_spread)")
      .def_property_readonly(
          "body_R_mag",
          [](const Simulation& s) {
            return read_only(py::array(py::cast(s.body_R_mag)));
          },
          "(3, 3) rotation from the magnetometer's frame to the body frame")
      .def_readonly("mag_delay_s", &Simulation::mag_delay_s,
                    "the magnetometer's delay against the stamps simulated, s")
      .def_property_readonly(
          "accel_mps2",
          [](py::object self) {
            return rows_view(self.cast<Simulation&>().accel_mps2, self);
          },
          "(N, 3) accelerometer, body frame, m/s^2 (with inertial; else (0, 3))")
      .def_property_readonly(
          "gyro_radps",
          [](py::object self) {
            return rows_view(self.cast<Simulation&>().gyro_radps, self);
          },
          "(N, 3) gyroscope, body frame, rad/s: the body rate at the stamps, bias and "
          "noise included (with inertial; else (0, 3))")
      .def_readonly("truth", &Simulation::truth, "the Calibration simulated")
      .def("__len__", [](const Simulation& s) { return s.raw.cols(); })
      .def("__repr__", [](const Simulation& s) {
        return "<Simulation: " + std::to_string(s.raw.cols()) + " samples>";
      });

  const SimulationOptions d;
  auto vector_of = [](const Eigen::Vector3d& v) {
    return std::vector<double>{v.x(), v.y(), v.z()};
  };
  m.def(
      "simulate",
      [](std::int64_t samples, const std::string& trajectory,
         std::optional<magcal::Calibration> truth, std::uint64_t seed, double noise_sigma,
         double quantisation, double inclination_deg, double max_tilt_deg,
         double cap_half_angle_deg, double outlier_fraction, int outlier_burst_length,
         double outlier_magnitude, double rate_hz, double angular_rate_rms_radps,
         double angular_rate_correlation_s, double vehicle_speed_mps,
         double vehicle_turn_rate_radps, py::object lever_arm_m, double wander_m,
         double wander_correlation_s, double gradient_spread, double disturbance_rms,
         double disturbance_correlation_s, double dwell_fraction, int dwell_attitudes,
         py::object offset_drift, bool inertial, double gravity_mps2,
         double accel_noise_mps2, double gyro_noise_radps, py::object gyro_bias_radps,
         py::object body_R_mag, double mag_delay_s) {
        const Scenario scenario{angular_rate_rms_radps,
                                angular_rate_correlation_s,
                                vehicle_speed_mps,
                                vehicle_turn_rate_radps,
                                std::move(lever_arm_m),
                                wander_m,
                                wander_correlation_s,
                                gradient_spread,
                                disturbance_rms,
                                disturbance_correlation_s,
                                dwell_fraction,
                                dwell_attitudes,
                                std::move(offset_drift),
                                inertial,
                                gravity_mps2,
                                accel_noise_mps2,
                                gyro_noise_radps,
                                std::move(gyro_bias_radps),
                                std::move(body_R_mag),
                                mag_delay_s};
        return simulate(samples, trajectory, std::move(truth), seed, noise_sigma,
                        quantisation, inclination_deg, max_tilt_deg, cap_half_angle_deg,
                        outlier_fraction, outlier_burst_length, outlier_magnitude,
                        rate_hz, scenario);
      },
      kSimulateDoc, py::kw_only(), py::arg("samples") = d.samples,
      py::arg("trajectory") = "figure-eight", py::arg("truth") = py::none(),
      py::arg("seed") = d.seed, py::arg("noise_sigma") = d.noise_sigma,
      py::arg("quantisation") = d.quantisation,
      py::arg("inclination_deg") = d.inclination_deg,
      py::arg("max_tilt_deg") = d.max_tilt_deg,
      py::arg("cap_half_angle_deg") = d.cap_half_angle_deg,
      py::arg("outlier_fraction") = d.outlier_fraction,
      py::arg("outlier_burst_length") = d.outlier_burst_length,
      py::arg("outlier_magnitude") = d.outlier_magnitude, py::arg("rate_hz") = d.rate_hz,
      py::arg("angular_rate_rms_radps") = d.angular_rate_rms_radps,
      py::arg("angular_rate_correlation_s") = d.angular_rate_correlation_s,
      py::arg("vehicle_speed_mps") = d.vehicle_speed_mps,
      py::arg("vehicle_turn_rate_radps") = d.vehicle_turn_rate_radps,
      py::arg("lever_arm_m") = vector_of(d.lever_arm_m), py::arg("wander_m") = d.wander_m,
      py::arg("wander_correlation_s") = d.wander_correlation_s,
      py::arg("gradient_spread") = d.gradient_spread,
      py::arg("disturbance_rms") = d.disturbance_rms,
      py::arg("disturbance_correlation_s") = d.disturbance_correlation_s,
      py::arg("dwell_fraction") = d.dwell_fraction,
      py::arg("dwell_attitudes") = d.dwell_attitudes,
      py::arg("offset_drift") = vector_of(d.offset_drift),
      py::arg("inertial") = d.inertial, py::arg("gravity_mps2") = d.gravity_mps2,
      py::arg("accel_noise_mps2") = d.accel_noise_mps2,
      py::arg("gyro_noise_radps") = d.gyro_noise_radps,
      py::arg("gyro_bias_radps") = vector_of(d.gyro_bias_radps),
      py::arg("body_R_mag") = py::none(), py::arg("mag_delay_s") = d.mag_delay_s);
  m.def(
      "make_distortion", &make_distortion, py::arg("offset"), py::arg("semi_axes"),
      py::arg("field_strength"),
      py::arg("rotation_deg") = std::vector<double>{0.0, 0.0, 0.0},
      py::arg("units") = "uT",
      "A Calibration to simulate, as magcal_sim --offset --semi-axes --rotation --field "
      "builds it: offset b (raw units), the ellipsoid's semi-axes over the field, the "
      "soft-iron axes' rotation (angle-axis, degrees) and |h|.");
  m.def("thesis_truth", &magcal::thesis_truth,
        "The bundled sample's truth: the thesis's ellipsoid (centre (-14.27, 0.37, "
        "-74.57) uT) with a small rotation of its axes.");
}

}  // namespace magcal_python
