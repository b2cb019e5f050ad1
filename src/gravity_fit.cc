// The joint magnitude-and-dip fit. The model, residuals and guard: gravity_fit.h;
// the maths: docs/gravity.md.
#include "gravity_fit.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "ceres_loss.h"
#include "gravity_covariance.h"
#include "gravity_fit_cost.h"
#include "gravity_heading.h"
#include "gravity_residuals.h"
#include "robust_statistics.h"

namespace magcal::internal {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDegToRad = kPi / 180.0;
// Median of the chi-square distribution with 3 degrees of freedom.
constexpr double kChiSquare3Median = 2.365974;
// Ceres tolerances as in refine.cc: the estimate must be converged to well under its
// standard deviation (a relative cost change of 1e-10 leaves it about 0.001 sigma away
// at N = 14326).
constexpr double kFunctionTolerance = 1e-10;
constexpr double kGradientTolerance = 1e-14;
constexpr double kParameterTolerance = 1e-12;
// A dip within this of its bound counts as on the bound, radians (0.01 deg).
constexpr double kBoundMargin = 1e-4;

// What the fit needs per sample, fixed for a solve.
struct Data {
  const Eigen::Ref<const Eigen::Matrix3Xd>& raw;
  const Eigen::Ref<const Eigen::VectorXd>& weights;
  std::vector<Eigen::Index> static_index;  // the static samples
  Eigen::Matrix3Xd down;                   // unit down of each static sample
  std::vector<double> accel_norm;          // |a| of each static sample
  double sigma_m = 0.0;
  double sigma_a = 0.0;
};

// The noise's figures at an estimate (gravity_fit.h): the standard deviation and the
// expected value of |h_i| (every sample), the standard deviation of d_i (the static
// samples).
struct Sigmas {
  Eigen::VectorXd magnitude;
  Eigen::VectorXd magnitude_target;
  Eigen::VectorXd dip;
  Eigen::VectorXd dip_target;
};

Sigmas predicted_sigmas(const Data& data, const Parameters& p) {
  const Eigen::Matrix3d w = p.soft_iron();
  const Eigen::Matrix3d r = p.alignment();
  Sigmas sigmas;
  const double variance_m = data.sigma_m * data.sigma_m;
  const double trace_ww = (w * w).trace();
  sigmas.magnitude.resize(data.raw.cols());
  sigmas.magnitude_target.resize(data.raw.cols());
  for (Eigen::Index i = 0; i < data.raw.cols(); ++i) {
    const Eigen::Vector3d h = w * (data.raw.col(i) - p.offset);
    const double along = (w * h.normalized()).squaredNorm();
    sigmas.magnitude(i) = data.sigma_m * std::sqrt(along);
    // E|h + n| = |h| + tr(P Sigma_h P) / (2 |h|) to second order, Sigma_h = s^2 W W.
    sigmas.magnitude_target(i) = 1.0 + 0.5 * variance_m * (trace_ww - along) / h.norm();
  }
  const auto n = static_cast<Eigen::Index>(data.static_index.size());
  sigmas.dip.resize(n);
  sigmas.dip_target.resize(n);
  for (Eigen::Index k = 0; k < n; ++k) {
    const Eigen::Vector3d h = r * w * (data.raw.col(data.static_index[k]) - p.offset);
    const Eigen::Vector3d unit = h.normalized();
    const Eigen::Vector3d down = data.down.col(k);
    const Eigen::Vector3d h_across = down - down.dot(unit) * unit;  // P_h down
    const Eigen::Vector3d a_across = unit - unit.dot(down) * down;  // P_down h^
    const double mag = data.sigma_m * (w * r.transpose() * h_across).norm() / h.norm();
    const double acc = data.sigma_a * a_across.norm() / data.accel_norm[k];
    sigmas.dip(k) = std::sqrt(mag * mag + acc * acc);
    // V_k, the variance per tangent axis of h^ and of down (their mean over the two
    // axes): the Sampson-weighted dip residual's mean is sin(dip) (1 + V_k) to second
    // order (gravity_fit.h).
    const double tangent_mag = 0.5 * variance_m *
                               (trace_ww - (w * r.transpose() * unit).squaredNorm()) /
                               h.squaredNorm();
    const double tangent_acc =
        data.sigma_a * data.sigma_a / (data.accel_norm[k] * data.accel_norm[k]);
    sigmas.dip_target(k) = 1.0 + tangent_mag + tangent_acc;
  }
  return sigmas;
}

// d_i at an estimate (unscaled), against sin(dip) (1 + V_k).
Eigen::VectorXd dip_residuals(const Data& data, const Sigmas& sigmas,
                              const Parameters& p) {
  const auto n = static_cast<Eigen::Index>(data.static_index.size());
  Eigen::VectorXd d(n);
  for (Eigen::Index k = 0; k < n; ++k) {
    const Eigen::Vector3d h =
        p.alignment() * p.soft_iron() * (data.raw.col(data.static_index[k]) - p.offset);
    d(k) = h.normalized().dot(data.down.col(k)) - sigmas.dip_target(k) * std::sin(p.dip);
  }
  return d;
}

struct Solve {
  ceres::Solver::Summary summary;
  bool covariance_ok = false;
  Eigen::MatrixXd covariance;  // 13 x 13 (kGravityParameters), gravity_fit.h's order
  Eigen::MatrixXd structured;  // the same with the time-block sandwich's share
  double time_z = 0.0;
};

Solve solve(const Data& data, const Sigmas& sigmas, const GravityFitOptions& options,
            bool dip_free, bool want_covariance, Parameters* p) {
  const std::unique_ptr<ceres::LossFunction> loss =
      make_loss(options.loss, options.loss_scale);
  GravityCostInput input;
  input.raw = &data.raw;
  input.weights = &data.weights;
  input.static_index = &data.static_index;
  input.down = &data.down;
  input.accel_norm = &data.accel_norm;
  input.magnitude_target = &sigmas.magnitude_target;
  input.dip_target = &sigmas.dip_target;
  input.sigma_m = data.sigma_m;
  input.sigma_a = data.sigma_a;
  input.loss = loss.get();
  ceres::Problem problem;
  add_chunked_residuals(input, p, &problem);
  problem.SetManifold(p->rotation, new ceres::QuaternionManifold);
  if (dip_free) {
    const double bound = options.max_abs_dip_deg * kDegToRad;
    problem.SetParameterLowerBound(&p->dip, 0, -bound);
    problem.SetParameterUpperBound(&p->dip, 0, bound);
  } else {
    problem.SetParameterBlockConstant(&p->dip);
  }
  ceres::Solver::Options solver;
  solver.max_num_iterations = options.max_iterations;
  solver.num_threads = options.num_threads;
  solver.function_tolerance = kFunctionTolerance;
  solver.gradient_tolerance = kGradientTolerance;
  solver.parameter_tolerance = kParameterTolerance;
  solver.linear_solver_type = ceres::DENSE_QR;
  solver.logging_type = ceres::SILENT;
  Solve out;
  ceres::Solve(solver, &problem, &out.summary);
  if (want_covariance && out.summary.termination_type == ceres::CONVERGENCE)
    out.covariance_ok = joint_covariance(input, *p, dip_free, &out.covariance);
  if (out.covariance_ok) {
    const TimeStructure time = joint_time_structure(
        input, *p, options.time_blocks, options.structure_significance, out.covariance);
    out.structured = time.structured;
    out.time_z = time.z;
  }
  return out;
}

std::string degrees(double radians, int digits = 2) {
  char text[32];
  std::snprintf(text, sizeof(text), "%.*f", digits, radians / kDegToRad);
  return text;
}

}  // namespace

bool GravityFitOptions::Validate(std::string* error) const {
  auto fail = [error](const char* why) {
    if (error != nullptr) *error = why;
    return false;
  };
  if (!(gravity_mps2 > 0.0) || !std::isfinite(gravity_mps2))
    return fail("gravity must be positive and finite");
  if (!(static_accel_tolerance_mps2 > 0.0) || !(static_rate_tolerance_radps > 0.0))
    return fail("the static tolerances must be positive");
  if (!std::isnan(known_inclination_deg) &&
      !(known_inclination_deg >= -90.0 && known_inclination_deg <= 90.0))
    return fail("the known inclination must lie in [-90, 90] degrees");
  if (!(max_abs_dip_deg > 0.0 && max_abs_dip_deg < 90.0))
    return fail("max_abs_dip_deg must lie in (0, 90)");
  if (!(mag_noise_sigma >= 0.0) || !(accel_noise_mps2 >= 0.0) ||
      !std::isfinite(mag_noise_sigma) || !std::isfinite(accel_noise_mps2))
    return fail("the noise levels must be finite and non-negative");
  if (!(consistency_sigmas > 0.0)) return fail("consistency_sigmas must be positive");
  if (!(min_dip_excess >= 0.0)) return fail("min_dip_excess must be non-negative");
  if (!(max_misalignment_deg > 0.0 && max_misalignment_deg <= 180.0))
    return fail("max_misalignment_deg must lie in (0, 180]");
  if (min_static_samples < 1) return fail("min_static_samples must be at least 1");
  if (!(min_heading_spread >= 0.0 && min_heading_spread < 1.0))
    return fail("min_heading_spread must lie in [0, 1)");
  if (!(loss_scale > 0.0)) return fail("the loss scale must be positive");
  if (max_iterations < 1 || num_threads < 1)
    return fail("max_iterations and num_threads must be at least 1");
  if (time_blocks < 2 || !(structure_significance > 1.0))
    return fail("time_blocks must be at least 2 and structure_significance above 1");
  return true;
}

const char* to_string(GravityFitStatus status) {
  switch (status) {
    case GravityFitStatus::kOk:
      return "ok";
    case GravityFitStatus::kInvalidInput:
      return "invalid input";
    case GravityFitStatus::kTooFewStatic:
      return "too few static samples";
    case GravityFitStatus::kNoConvergence:
      return "no convergence";
    case GravityFitStatus::kDegenerate:
      return "degenerate";
    case GravityFitStatus::kPoorlyDetermined:
      return "poorly determined";
    case GravityFitStatus::kInconsistent:
      return "dip inconsistent";
  }
  return "unknown";
}

std::string GravityFitResult::BriefReport() const {
  const Eigen::AngleAxisd misalignment(alignment);
  char text[256];
  std::snprintf(text, sizeof(text),
                "gravity fit: %s, %lld static samples, dip %s deg%s, misalignment %s "
                "deg, dip chi2 %.2f, predicted heading error %.3f deg",
                to_string(status), static_cast<long long>(static_samples),
                degrees(dip_rad).c_str(), dip_fixed ? " (given)" : "",
                degrees(misalignment.angle()).c_str(), dip_chi2,
                predicted_heading_error_deg);
  return message.empty() ? text : std::string(text) + ": " + message;
}

std::vector<bool> static_samples(const Eigen::Ref<const Eigen::Matrix3Xd>& accel,
                                 const Eigen::Ref<const Eigen::Matrix3Xd>& gyro,
                                 const GravityFitOptions& options) {
  std::vector<bool> is_static(static_cast<std::size_t>(accel.cols()), false);
  const bool has_gyro = gyro.cols() == accel.cols() && gyro.cols() > 0;
  for (Eigen::Index i = 0; i < accel.cols(); ++i) {
    if (!accel.col(i).allFinite()) continue;
    if (std::abs(accel.col(i).norm() - options.gravity_mps2) >=
        options.static_accel_tolerance_mps2)
      continue;
    if (has_gyro && !(gyro.col(i).norm() < options.static_rate_tolerance_radps)) continue;
    is_static[static_cast<std::size_t>(i)] = true;
  }
  return is_static;
}

double second_difference_sigma(const Eigen::Ref<const Eigen::Matrix3Xd>& series,
                               const std::vector<bool>& keep) {
  auto kept = [&](Eigen::Index i) {
    return (keep.empty() || keep[static_cast<std::size_t>(i)]) &&
           series.col(i).allFinite();
  };
  std::vector<double> squares;
  for (Eigen::Index i = 1; i + 1 < series.cols(); ++i) {
    if (!kept(i - 1) || !kept(i) || !kept(i + 1)) continue;
    squares.push_back(
        (series.col(i + 1) - 2.0 * series.col(i) + series.col(i - 1)).squaredNorm());
  }
  if (squares.empty()) return 0.0;
  const auto middle = squares.begin() + static_cast<std::ptrdiff_t>(squares.size() / 2);
  std::nth_element(squares.begin(), middle, squares.end());
  return std::sqrt(*middle / (6.0 * kChiSquare3Median));
}

namespace {

// The input checks of fit_with_gravity(); an empty string when they pass.
std::string input_error(const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
                        const Eigen::Ref<const Eigen::Matrix3Xd>& accel,
                        const Eigen::Ref<const Eigen::Matrix3Xd>& gyro,
                        const Eigen::Ref<const Eigen::VectorXd>& weights,
                        const Ellipsoid& start, const GravityFitOptions& options) {
  std::string error;
  if (!options.Validate(&error)) return "gravity fit options: " + error;
  if (accel.cols() != raw.cols())
    return "the accelerometer has " + std::to_string(accel.cols()) + " samples for " +
           std::to_string(raw.cols()) + " magnetometer samples";
  if (gyro.cols() != 0 && gyro.cols() != raw.cols())
    return "the gyroscope has " + std::to_string(gyro.cols()) + " samples for " +
           std::to_string(raw.cols()) + " magnetometer samples";
  if (weights.size() != raw.cols()) return "one weight per sample is needed";
  if (!raw.allFinite()) return "the magnetometer samples must be finite";
  if (!(weights.array() >= 0.0).all() || !weights.allFinite())
    return "the weights must be finite and non-negative";
  if (!EllipsoidProjector(start).valid()) return "the starting ellipsoid is not valid";
  return {};
}

// The static samples' down vectors, the noise levels and the start.
Data prepare(const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
             const Eigen::Ref<const Eigen::Matrix3Xd>& accel,
             const Eigen::Ref<const Eigen::Matrix3Xd>& gyro,
             const Eigen::Ref<const Eigen::VectorXd>& weights,
             const GravityFitOptions& options) {
  Data data{raw, weights, {}, {}, {}, 0.0, 0.0};
  const std::vector<bool> is_static = static_samples(accel, gyro, options);
  for (Eigen::Index i = 0; i < raw.cols(); ++i) {
    if (is_static[static_cast<std::size_t>(i)] && weights(i) > 0.0)
      data.static_index.push_back(i);
  }
  data.down.resize(3, static_cast<Eigen::Index>(data.static_index.size()));
  for (std::size_t k = 0; k < data.static_index.size(); ++k) {
    const Eigen::Vector3d a = accel.col(data.static_index[k]);
    data.down.col(static_cast<Eigen::Index>(k)) = -a.normalized();
    data.accel_norm.push_back(a.norm());
  }
  data.sigma_m = options.mag_noise_sigma > 0.0 ? options.mag_noise_sigma
                                               : second_difference_sigma(raw, {});
  data.sigma_a = options.accel_noise_mps2 > 0.0
                     ? options.accel_noise_mps2
                     : second_difference_sigma(accel, is_static);
  return data;
}

Parameters start_parameters(const Data& data, const Ellipsoid& start,
                            const GravityFitOptions& options) {
  Parameters p;
  p.offset = start.centre;
  const Eigen::Matrix3d w = start.shape.inverse();
  p.upper = upper_triangle(0.5 * (w + w.transpose()));
  if (!std::isnan(options.known_inclination_deg)) {
    p.dip = options.known_inclination_deg * kDegToRad;
    return p;
  }
  double sum = 0.0;
  for (std::size_t k = 0; k < data.static_index.size(); ++k) {
    const Eigen::Vector3d h = w * (data.raw.col(data.static_index[k]) - p.offset);
    sum += h.normalized().dot(data.down.col(static_cast<Eigen::Index>(k)));
  }
  const double bound = (options.max_abs_dip_deg - 1.0) * kDegToRad;
  const double mean =
      sum / static_cast<double>(std::max<std::size_t>(1, data.static_index.size()));
  p.dip = std::clamp(std::asin(std::clamp(mean, -1.0, 1.0)), -bound, bound);
  return p;
}

// Why too few samples are static, with the log's median |a| and |omega| (a stuck, unread
// or mis-scaled sensor shows there).
std::string too_few_static(const Eigen::Ref<const Eigen::Matrix3Xd>& accel,
                           const Eigen::Ref<const Eigen::Matrix3Xd>& gyro,
                           std::int64_t found, const GravityFitOptions& options) {
  auto median_norm = [](const Eigen::Ref<const Eigen::Matrix3Xd>& series) {
    std::vector<double> norms;
    for (Eigen::Index i = 0; i < series.cols(); ++i) {
      if (series.col(i).allFinite()) norms.push_back(series.col(i).norm());
    }
    return norms.empty() ? 0.0 : median_in_place(&norms);
  };
  char text[400];
  int used = std::snprintf(
      text, sizeof(text),
      "%lld static samples (need %lld): |a| must lie within %.3g m/s^2 "
      "of g (%.5g; the log's median |a| is %.4g m/s^2)",
      static_cast<long long>(found), static_cast<long long>(options.min_static_samples),
      options.static_accel_tolerance_mps2, options.gravity_mps2, median_norm(accel));
  if (gyro.cols() == accel.cols() && gyro.cols() > 0 && used > 0) {
    std::snprintf(text + used, sizeof(text) - static_cast<std::size_t>(used),
                  " and the rate below %.3g rad/s (median |omega| %.3g rad/s)",
                  options.static_rate_tolerance_radps, median_norm(gyro));
  }
  return std::string(text) + ": hold the device still at several headings";
}

// The guard's sentence for static samples whose headings do not turn.
std::string unturned(double spread) {
  return "the static samples' headings do not turn (circular variance " +
         std::to_string(spread) +
         "): the alignment cannot be told; hold the device still at more headings";
}

void set_status(GravityFitStatus status, std::string message, GravityFitResult* result) {
  result->status = status;
  result->message = std::move(message);
  result->dip_consistent = status == GravityFitStatus::kOk;
}

// The estimate's figures and the guard's verdict, after the second solve.
void judge(const Data& data, const Parameters& p, const Solve& last,
           const GravityFitOptions& options, GravityFitResult* result) {
  const StaticView view{data.raw, data.static_index, data.down};
  const Sigmas sigmas = predicted_sigmas(data, p);
  const Eigen::VectorXd d = dip_residuals(data, sigmas, p);
  result->dip_chi2 = (d.array() / sigmas.dip.array()).square().mean();
  result->dip_residual_rms = std::sqrt(d.squaredNorm() / static_cast<double>(d.size()));
  result->dip_predicted_rms =
      std::sqrt(sigmas.dip.squaredNorm() / static_cast<double>(d.size()));
  const Eigen::Matrix3d w = p.soft_iron();
  result->magnitude_residual_rms =
      std::sqrt(((w * (data.raw.colwise() - p.offset)).colwise().norm().array() - 1.0)
                    .square()
                    .mean());
  result->heading_spread = heading_spread(static_headings(view, p));
  if (last.summary.termination_type != ceres::CONVERGENCE) {
    set_status(GravityFitStatus::kNoConvergence,
               "the joint fit did not converge (" + last.summary.message + ")", result);
    return;
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(w);
  if (!(eigen.eigenvalues().minCoeff() > 0.0)) {
    set_status(GravityFitStatus::kDegenerate,
               "the joint fit's soft iron is not positive definite", result);
    return;
  }
  const double bound = options.max_abs_dip_deg * kDegToRad;
  if (!result->dip_fixed && std::abs(p.dip) > bound - kBoundMargin) {
    set_status(GravityFitStatus::kDegenerate,
               "the dip ran to its bound of +-" + degrees(bound, 0) +
                   " deg: the fit collapsed the horizontal field onto gravity (give "
                   "the inclination, or calibrate from the magnitude alone)",
               result);
    return;
  }
  const double turned = Eigen::AngleAxisd(p.alignment()).angle();
  if (turned > options.max_misalignment_deg * kDegToRad) {
    set_status(GravityFitStatus::kDegenerate,
               "the joint fit turned the magnetometer's frame by " + degrees(turned, 1) +
                   " deg against the accelerometer's (more than " +
                   degrees(options.max_misalignment_deg * kDegToRad, 0) +
                   "): a false minimum; calibrate from the magnitude alone",
               result);
    return;
  }
  if (result->heading_spread < options.min_heading_spread) {
    set_status(GravityFitStatus::kDegenerate, unturned(result->heading_spread), result);
    return;
  }
  if (!last.covariance_ok) {
    set_status(GravityFitStatus::kPoorlyDetermined,
               "the joint fit's information matrix is singular: the samples do not "
               "determine the alignment",
               result);
    return;
  }
  result->covariance = last.covariance;
  const Eigen::MatrixXd jacobian = heading_jacobian(view, p);
  result->predicted_heading_error_deg = predicted_heading_deg(jacobian, last.covariance);
  result->structured_covariance = last.structured;
  result->predicted_heading_error_structured_deg =
      predicted_heading_deg(jacobian, last.structured);
  result->time_structure_z = last.time_z;
  const double limit = 1.0 + std::max(options.min_dip_excess,
                                      options.consistency_sigmas *
                                          std::sqrt(2.0 / static_cast<double>(d.size())));
  result->dip_chi2_limit = limit;
  if (result->dip_chi2 > limit) {
    char text[320];
    std::snprintf(text, sizeof(text),
                  "the dip residual is %.2fx its predicted noise (chi2 %.2f > %.2f): the "
                  "angle between the field and gravity varies over the log (a field "
                  "varying with position, nearby iron, or motion while taken as still); "
                  "use the magnitude-only fit",
                  std::sqrt(result->dip_chi2), result->dip_chi2, limit);
    set_status(GravityFitStatus::kInconsistent, text, result);
    return;
  }
  set_status(GravityFitStatus::kOk, "", result);
}

}  // namespace

GravityFitResult fit_with_gravity(const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
                                  const Eigen::Ref<const Eigen::Matrix3Xd>& accel,
                                  const Eigen::Ref<const Eigen::Matrix3Xd>& gyro,
                                  const Eigen::Ref<const Eigen::VectorXd>& weights,
                                  const Ellipsoid& start,
                                  const GravityFitOptions& options) {
  GravityFitResult result;
  const std::string error = input_error(raw, accel, gyro, weights, start, options);
  if (!error.empty()) {
    set_status(GravityFitStatus::kInvalidInput, error, &result);
    return result;
  }
  const Data data = prepare(raw, accel, gyro, weights, options);
  result.static_samples = static_cast<std::int64_t>(data.static_index.size());
  result.mag_noise_sigma = data.sigma_m;
  result.accel_noise_mps2 = data.sigma_a;
  if (result.static_samples < options.min_static_samples) {
    set_status(GravityFitStatus::kTooFewStatic,
               too_few_static(accel, gyro, result.static_samples, options), &result);
    return result;
  }
  if (!(data.sigma_m > 0.0) || !(data.sigma_a > 0.0)) {
    set_status(
        GravityFitStatus::kInvalidInput,
        std::string("the ") +
            (data.sigma_m > 0.0 ? "accelerometer's" : "magnetometer's") +
            " noise could not be estimated: its readings do not change from sample "
            "to sample (a sensor stuck or not read, or values repeated)",
        &result);
    return result;
  }
  result.dip_fixed = !std::isnan(options.known_inclination_deg);
  Parameters p = start_parameters(data, start, options);
  // At the start already: static samples all at one heading (a log that rests at one
  // pose) leave the rotation free, and the solve would wander to a false minimum.
  const StaticView view{data.raw, data.static_index, data.down};
  result.heading_spread = heading_spread(static_headings(view, p));
  if (result.heading_spread < options.min_heading_spread) {
    set_status(GravityFitStatus::kDegenerate, unturned(result.heading_spread), &result);
    return result;
  }
  // The bias terms c_i at the start: O(sigma^2), their change with W is far below it.
  const Solve last =
      solve(data, predicted_sigmas(data, p), options, !result.dip_fixed, true, &p);
  result.iterations = static_cast<int>(last.summary.iterations.size()) - 1;
  result.report = last.summary.BriefReport();
  result.offset = p.offset;
  result.soft_iron = p.soft_iron();
  result.alignment = p.alignment();
  result.dip_rad = p.dip;
  judge(data, p, last, options, &result);
  return result;
}

}  // namespace magcal::internal
