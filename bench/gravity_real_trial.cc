// Issue 13 on the shared BROAD trial 02 (tests/support/real_trial.h), level half: the
// samples whose optical attitude is within 25 deg of level (a vehicle's attitudes). For
// K distortion draws (S, b) of the magnetometer, in two fields:
//   - recorded: the trial's own magnetometer (the lab's field, which varies with
//     position);
//   - homogeneous: the field the optical attitude predicts for one constant world field
//     (the recorded field's mean), h_i = R(q_i)^T f0, plus white noise of the recorded
//     magnetometer's level (second differences), as outdoors;
// it prints the magnitude-only refinement's heading error (deg RMS under the optical
// attitude), fit()'s verdict, and the joint fit's status, heading error and prediction.
// Exits 0 with a message when the real data is absent.
//
// With --pipeline it runs magcal's fit() instead, on the log with its accelerometer and
// with the accelerometer turned off, on the level half (both fields) and on the full
// trials 02 and 21 (run_pipeline()).
//
// Run: build/release/bench/gravity_real_trial [--draws K] [--truth-start] [--pipeline]
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>

#include "algebraic_fit.h"
#include "gravity_fit.h"
#include "magcal/fit.h"
#include "refine.h"
#include "support/real_trial.h"

namespace {

namespace internal = magcal::internal;
namespace ts = magcal::test_support;

constexpr double kMaxTiltDeg = 25.0;
constexpr double kDegToRad = 3.14159265358979323846 / 180.0;

// The homogeneous stand-in: one world field f0 (the recorded one's mean) seen under the
// optical attitude, plus white noise sigma per axis.
ts::RealTrial homogeneous(const ts::RealTrial& level, double sigma, std::uint64_t seed) {
  ts::RealTrial out = level;
  Eigen::Vector3d f0 = Eigen::Vector3d::Zero();
  for (Eigen::Index i = 0; i < level.size(); ++i)
    f0 += level.body_to_enu[static_cast<std::size_t>(i)] * level.mag_uT.col(i);
  f0 /= static_cast<double>(level.size());
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, sigma);
  for (Eigen::Index i = 0; i < level.size(); ++i) {
    const Eigen::Vector3d h =
        level.body_to_enu[static_cast<std::size_t>(i)].conjugate() * f0;
    out.mag_uT.col(i) = h + Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
  }
  out.name = level.name + ", homogeneous";
  return out;
}

// truth_start: start the joint fit at the true calibration instead (a diagnosis: is
// the estimator or its start at fault).
void run(const ts::RealTrial& trial, int draws, bool truth_start) {
  for (int draw = 0; draw < draws; ++draw) {
    const ts::Distortion distortion =
        ts::draw_distortion(1 + static_cast<std::uint64_t>(draw));
    const Eigen::Matrix3Xd raw = distortion.apply(trial.mag_uT);
    const magcal::FitSummary summary = magcal::fit(raw, magcal::FitOptions());
    // The magnitude-only start: the symmetric algebraic fit and its refinement, or,
    // where the level band does not fix an ellipsoid, the algebraic sphere.
    internal::AlgebraicFit start =
        internal::algebraic_fit(raw, magcal::Model::kSymmetric);
    internal::Ellipsoid ellipsoid;
    internal::RefineResult refined;
    if (start.status == magcal::FitStatus::kOk)
      refined = internal::refine(raw, start, internal::RefineOptions());
    if (refined.success) {
      ellipsoid = refined.ellipsoid;
    } else {
      start = internal::algebraic_fit(raw, magcal::Model::kSphere);
      ellipsoid = start;
    }
    if (truth_start) {
      ellipsoid.centre = distortion.offset;
      ellipsoid.shape = distortion.scale;  // M = S at unit field when |m_true| = 1
      ellipsoid.shape *= trial.mag_uT.colwise().norm().mean();
    }
    magcal::Calibration magnitude;
    magnitude.offset = ellipsoid.centre;
    magnitude.soft_iron = ellipsoid.shape.inverse();
    const Eigen::VectorXd weights = Eigen::VectorXd::Ones(raw.cols());
    const internal::GravityFitResult joint =
        internal::fit_with_gravity(raw, trial.acc_mps2, trial.gyr_radps, weights,
                                   ellipsoid, internal::GravityFitOptions());
    magcal::Calibration aligned;
    aligned.offset = joint.offset;
    aligned.soft_iron = joint.alignment * joint.soft_iron;  // apply() = R W (m - b)
    std::printf(
        "%s draw %d (n %lld): magnitude-only (%s) %.2f deg (fit(): %s); joint: %s, %.2f "
        "deg, "
        "predicted %.3f, dip %.2f deg, dip chi2 %.2f, %lld static, misalignment %.2f "
        "deg\n",
        trial.name.c_str(), draw + 1, static_cast<long long>(raw.cols()),
        refined.success ? "refined" : "sphere",
        ts::heading_error_deg(trial, raw, magnitude),
        summary.ok() ? "accepted" : summary.message.substr(0, 60).c_str(),
        internal::to_string(joint.status), ts::heading_error_deg(trial, raw, aligned),
        joint.predicted_heading_error_deg, joint.dip_rad / kDegToRad, joint.dip_chi2,
        static_cast<long long>(joint.static_samples),
        Eigen::AngleAxisd(joint.alignment).angle() / kDegToRad);
    if (!joint.ok()) std::printf("  joint: %s\n", joint.message.c_str());
  }
}

// magcal's fit() on the trial as a log with its accelerometer, against the same with
// the accelerometer turned off (magnitude-only): status, the heading error measured under
// the optical attitude and the one predicted, and the joint fit's figures.
void run_pipeline(const ts::RealTrial& trial, int draws) {
  for (int draw = 0; draw < draws; ++draw) {
    const ts::Distortion distortion =
        ts::draw_distortion(1 + static_cast<std::uint64_t>(draw));
    const magcal::Samples samples = ts::distorted_samples(trial, distortion);
    magcal::FitOptions magnitude_options;
    magnitude_options.accelerometer.use = false;
    const magcal::FitSummary magnitude = magcal::fit(samples, magnitude_options);
    const magcal::FitSummary with = magcal::fit(samples, magcal::FitOptions());
    auto measured = [&](const magcal::FitSummary& s) {
      return s.calibration.Validate(nullptr)
                 ? ts::heading_error_deg(trial, samples.raw, s.calibration)
                 : std::nan("");
    };
    const magcal::FitSummary::Gravity& g = with.gravity;
    std::printf(
        "%s draw %d (n %lld): magnitude-only %s %.3f deg (predicted %.3f); with the "
        "accelerometer %s %.3f deg (predicted %.3f over %s), joint %s%s: dip %.2f deg, "
        "chi2 %.2f (limit %.2f), %lld static, misalignment %.2f deg (sigma %.2f), "
        "joint predicted %.3f (noise %.3f)\n",
        trial.name.c_str(), draw + 1, static_cast<long long>(samples.raw.cols()),
        magnitude.ok() ? "accepted" : "refused", measured(magnitude),
        magnitude.predicted_heading_error_deg, with.ok() ? "accepted" : "refused",
        measured(with), with.predicted_heading_error_deg,
        magcal::to_string(with.heading_envelope), g.status.c_str(),
        g.used ? " (used)" : "", g.dip_deg, g.dip_chi2, g.dip_chi2_limit,
        static_cast<long long>(g.static_samples), g.misalignment_deg,
        g.misalignment_sigma_deg, g.predicted_heading_error_deg,
        g.predicted_heading_error_noise_deg);
    std::printf("  accelerometer: %s\n", g.reason.c_str());
    if (!with.ok()) std::printf("  refusal: %s\n", with.message.c_str());
  }
}

}  // namespace

int main(int argc, char** argv) {
  int draws = 3;
  bool truth_start = false;
  bool pipeline = false;
  for (int i = 1; i < argc; ++i) {
    const std::string flag = argv[i];
    if (flag == "--draws" && i + 1 < argc) {
      draws = std::atoi(argv[++i]);
    } else if (flag == "--truth-start") {
      truth_start = true;
    } else if (flag == "--pipeline") {
      pipeline = true;
    } else {
      std::fprintf(stderr, "usage: %s [--draws K] [--truth-start] [--pipeline]\n",
                   argv[0]);
      return 2;
    }
  }
  ts::RealTrial trial;
  const ts::TrialLoad load =
      ts::load_broad_trial(ts::BroadTrial::k02SlowRotation, &trial);
  if (!load.ok()) {
    std::printf("%s\n", load.message.c_str());
    return load.status == ts::TrialStatus::kAbsent ? 0 : 1;
  }
  const ts::RealTrial level = ts::level_part(trial, kMaxTiltDeg);
  const double sigma = internal::second_difference_sigma(level.mag_uT, {});
  std::printf("%s: %lld level samples of %lld, magnetometer noise %.3f uT per axis\n",
              trial.name.c_str(), static_cast<long long>(level.size()),
              static_cast<long long>(trial.size()), sigma);
  if (!pipeline) {
    run(level, draws, truth_start);
    run(homogeneous(level, sigma, 7), draws, truth_start);
    return 0;
  }
  run_pipeline(level, draws);
  run_pipeline(homogeneous(level, sigma, 7), draws);
  run_pipeline(trial, draws);
  ts::RealTrial trial21;
  if (ts::load_broad_trial(ts::BroadTrial::k21FastCombined, &trial21).ok())
    run_pipeline(trial21, draws);
  return 0;
}
