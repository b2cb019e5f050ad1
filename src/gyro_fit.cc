// The gyroscope-aided fit (gyro_fit.h).
#include "gyro_fit.h"

#include <ceres/ceres.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstdio>
#include <memory>

#include "gyro_fit_cost.h"

namespace magcal::internal {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kRadToDeg = 180.0 / kPi;
// Ceres tolerances. A relative cost change of 1e-10 leaves the parameters within
// sqrt(1e-10 N) standard deviations of the optimum: 0.001 at N = 14326.
constexpr double kFunctionTolerance = 1e-10;
constexpr double kGradientTolerance = 1e-14;
constexpr double kParameterTolerance = 1e-12;
// Of the rounds before the last: a relative cost change of 1e-6 leaves the parameters
// within sqrt(1e-6 N) standard deviations of the round's optimum (0.1 at N = 14326),
// and the next round starts there.
constexpr double kRoundTolerance = 1e-6;

void fail(GyroFitStatus status, std::string message, GyroFitResult* result) {
  result->status = status;
  result->message = std::move(message);
}

std::string input_error(const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
                        const Eigen::Ref<const Eigen::Matrix3Xd>& gyro,
                        const std::vector<double>& time_s,
                        const Eigen::Ref<const Eigen::VectorXd>& weights,
                        const Ellipsoid& start, const GyroFitOptions& options) {
  std::string why;
  if (!options.Validate(&why)) return "invalid options: " + why;
  if (gyro.cols() != raw.cols() || weights.size() != raw.cols() ||
      static_cast<Eigen::Index>(time_s.size()) != raw.cols()) {
    return "the gyroscope, time and weights must have one entry per sample";
  }
  if (!raw.allFinite()) return "the magnetometer has values that are not numbers";
  if (!start.shape.allFinite() || !start.centre.allFinite() ||
      !(Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(start.shape)
            .eigenvalues()
            .minCoeff() > 0.0)) {
    return "the start is not an ellipsoid";
  }
  return "";
}

// RMS per axis of the rotation rows (unscaled; weighted by the pairs' weights). The
// magnitude rows' RMS is the quadratic's: sigma_m^2 = cost0 / sum of the weights.
double rotation_rms(const GyroCostInput& input, const GyroParameters& p) {
  GyroCostInput unscaled = input;
  unscaled.sigma_r = 1.0;
  double sum = 0.0, count = 0.0;
  for (const GyroPair& pair : *input.pairs) {
    sum += pair.weight * rotation_rows(unscaled, pair, p, nullptr).squaredNorm();
    count += 3.0 * pair.weight;
  }
  return std::sqrt(sum / count);
}

// RMS per axis of W (m_j - m_i) over the pairs (weighted as the rotation rows).
double change_rms(const GyroCostInput& input, const GyroParameters& p) {
  const Eigen::Matrix3d w = p.soft_iron();
  double sum = 0.0, count = 0.0;
  for (const GyroPair& pair : *input.pairs) {
    sum += pair.weight *
           (w * (input.raw->col(pair.j) - input.raw->col(pair.i))).squaredNorm();
    count += 3.0 * pair.weight;
  }
  return count > 0.0 ? std::sqrt(sum / count) : 0.0;
}

// The magnitude rows' weights: every k-th sample's weighted k when there are more than
// `most` samples (GyroFitOptions::max_magnitude_samples), else the weights.
Eigen::VectorXd thinned_weights(const Eigen::Ref<const Eigen::VectorXd>& weights,
                                std::int64_t most) {
  const Eigen::Index n = weights.size();
  if (n <= most) return weights;
  const Eigen::Index stride = (n + most - 1) / most;
  Eigen::VectorXd out = Eigen::VectorXd::Zero(n);
  for (Eigen::Index i = 0; i < n; i += stride)
    out(i) = static_cast<double>(stride) * weights(i);
  return out;
}

double rms_turn_deg(const std::vector<GyroPair>& pairs) {
  double sum = 0.0;
  for (const GyroPair& pair : pairs) sum += pair.angle_rad * pair.angle_rad;
  return pairs.empty() ? 0.0
                       : kRadToDeg * std::sqrt(sum / static_cast<double>(pairs.size()));
}

// A solve; `last`: to the full tolerances, else to kRoundTolerance (the noise levels
// and the integration still change after it).
ceres::Solver::Summary solve(const GyroCostInput& input, const GyroFitOptions& options,
                             bool last, GyroParameters* p) {
  ceres::Problem problem;
  add_gyro_residuals(input, p, &problem);
  problem.SetParameterLowerBound(&p->delay, 0, -options.max_delay_s);
  problem.SetParameterUpperBound(&p->delay, 0, options.max_delay_s);
  ceres::Solver::Options solver;
  solver.max_num_iterations = options.max_iterations;
  solver.num_threads = options.num_threads;
  solver.function_tolerance = last ? kFunctionTolerance : kRoundTolerance;
  solver.gradient_tolerance = kGradientTolerance;
  solver.parameter_tolerance = last ? kParameterTolerance : kRoundTolerance;
  solver.linear_solver_type = ceres::DENSE_QR;
  solver.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(solver, &problem, &summary);
  return summary;
}

// The time-block sandwich C (sum_b g_b g_b^T) C B / (B - 13), C the inverse information.
bool sandwich(const GyroCostInput& input, const GyroParameters& p, int blocks,
              Eigen::MatrixXd* covariance) {
  GyroMatrix information, outer;
  if (!gyro_sandwich_terms(input, p, blocks, &information, &outer)) return false;
  const Eigen::LDLT<GyroMatrix> ldlt(information);
  if (ldlt.info() != Eigen::Success || !(ldlt.vectorD().minCoeff() > 0.0)) return false;
  const GyroMatrix inverse = ldlt.solve(GyroMatrix::Identity());
  const double correction = static_cast<double>(blocks) /
                            static_cast<double>(std::max(1, blocks - kGyroParameters));
  *covariance = correction * inverse * outer * inverse;
  return covariance->allFinite();
}

}  // namespace

const char* to_string(GyroFitStatus status) {
  switch (status) {
    case GyroFitStatus::kOk:
      return "ok";
    case GyroFitStatus::kInvalidInput:
      return "invalid input";
    case GyroFitStatus::kTooFewPairs:
      return "too few pairs";
    case GyroFitStatus::kNoConvergence:
      return "no convergence";
    case GyroFitStatus::kDegenerate:
      return "degenerate";
    case GyroFitStatus::kInconsistent:
      return "inconsistent";
  }
  return "unknown";
}

bool GyroFitOptions::Validate(std::string* error) const {
  auto bad = [error](const char* why) {
    if (error != nullptr) *error = why;
    return false;
  };
  if (!(pairs.pair_seconds > 0.0) || !std::isfinite(pairs.pair_seconds))
    return bad("pair_seconds must be a positive finite number");
  if (!(pairs.max_gap_s > 0.0)) return bad("max_gap_s must be positive");
  if (pairs.max_pairs < 1 || min_pairs < 1)
    return bad("the pair counts must be at least 1");
  if (!(max_delay_s > 0.0) || !std::isfinite(max_delay_s))
    return bad("max_delay_s must be a positive finite number");
  if (!(min_rms_turn_deg >= 0.0)) return bad("min_rms_turn_deg must not be negative");
  if (!(loss_scale > 0.0)) return bad("loss_scale must be positive");
  if (!(max_unexplained > 0.0)) return bad("max_unexplained must be positive");
  if (max_magnitude_samples < 1) return bad("max_magnitude_samples must be at least 1");
  if (outer_rounds < 1 || max_iterations < 1 || num_threads < 1)
    return bad("at least one round, iteration and thread");
  if (time_blocks < 2) return bad("at least 2 time blocks");
  return true;
}

namespace {

// Why the pairs cannot serve: too few, or they hardly turn.
std::string too_few_pairs(const GyroFitResult& result, const GyroFitOptions& options) {
  char text[300];
  std::snprintf(text, sizeof(text),
                "%lld pairs of samples %.3g s apart (need %lld) turning by %.2g deg RMS "
                "(need %.2g): turn the device while logging, with the gyroscope's "
                "readings on every line and no steps longer than %.3g s",
                static_cast<long long>(result.pairs), options.pairs.pair_seconds,
                static_cast<long long>(options.min_pairs), result.rms_turn_deg,
                options.min_rms_turn_deg, options.pairs.max_gap_s);
  return text;
}

// The estimate at p into *result and the checks of gyro_fit.h on it: convergence, W
// positive definite, the gyroscope explaining the field's turning, the timing off its
// bound, the sandwich covariance. kOk when all hold.
void judge(const GyroCostInput& input, const GyroParameters& p,
           const ceres::Solver::Summary& summary, const GyroFitOptions& options,
           GyroFitResult* result) {
  result->report = summary.BriefReport();
  result->offset = p.offset;
  result->soft_iron = p.soft_iron();
  result->delay_s = p.delay;
  result->bias_radps = p.bias;
  result->magnitude_sigma = input.sigma_m;
  result->rotation_sigma = input.sigma_r;
  if (summary.termination_type != ceres::CONVERGENCE) {
    fail(GyroFitStatus::kNoConvergence,
         "the gyroscope-aided fit did not converge (" + summary.message + ")", result);
    return;
  }
  if (!(Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(result->soft_iron)
            .eigenvalues()
            .minCoeff() > 0.0)) {
    fail(GyroFitStatus::kDegenerate,
         "the gyroscope-aided soft iron is not positive definite", result);
    return;
  }
  result->rotation_sigma = rotation_rms(input, p);
  result->change_rms = change_rms(input, p);
  if (result->rotation_sigma > options.max_unexplained * result->change_rms) {
    char text[400];
    std::snprintf(
        text, sizeof(text),
        "the gyroscope's rotations leave %.0f %% of how the field turns between "
        "samples %.3g s apart (at most %.0f %%): are its axes the "
        "magnetometer's, its unit (rad/s, deg/s) and the time column right?",
        100.0 * result->rotation_sigma / result->change_rms, options.pairs.pair_seconds,
        100.0 * options.max_unexplained);
    fail(GyroFitStatus::kInconsistent, text, result);
    return;
  }
  if (std::abs(p.delay) > 0.99 * options.max_delay_s) {
    char text[300];
    std::snprintf(
        text, sizeof(text),
        "the magnetometer's timing against the gyroscope ran to its bound of "
        "+-%.3g s: are the gyroscope's columns and the time column from this log?",
        options.max_delay_s);
    fail(GyroFitStatus::kDegenerate, text, result);
    return;
  }
  if (!sandwich(input, p, options.time_blocks, &result->covariance)) {
    fail(GyroFitStatus::kDegenerate,
         "the gyroscope-aided fit's information matrix is singular: the pairs do not "
         "determine the gyroscope's bias and timing",
         result);
    return;
  }
  result->status = GyroFitStatus::kOk;
}

}  // namespace

GyroFitResult fit_with_gyro(const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
                            const Eigen::Ref<const Eigen::Matrix3Xd>& gyro,
                            const std::vector<double>& time_s,
                            const Eigen::Ref<const Eigen::VectorXd>& weights,
                            const Ellipsoid& start, const GyroFitOptions& options) {
  GyroFitResult result;
  const std::string error = input_error(raw, gyro, time_s, weights, start, options);
  if (!error.empty()) {
    fail(GyroFitStatus::kInvalidInput, error, &result);
    return result;
  }
  GyroParameters p;
  p.offset = start.centre;
  const Eigen::Matrix3d w0 = start.shape.inverse();
  const Eigen::Matrix3d w = 0.5 * (w0 + w0.transpose());
  p.upper << w(0, 0), w(0, 1), w(0, 2), w(1, 1), w(1, 2), w(2, 2);

  const std::unique_ptr<ceres::LossFunction> loss(
      new ceres::HuberLoss(options.loss_scale));
  GyroCostInput input;
  input.raw = &raw;
  input.gyro = &gyro;
  const Eigen::VectorXd thinned = thinned_weights(weights, options.max_magnitude_samples);
  const Eigen::Ref<const Eigen::VectorXd> magnitude_weights(thinned);
  input.weights = &magnitude_weights;
  input.loss = loss.get();
  GyroPairs pairs;
  ceres::Solver::Summary summary;
  for (int round = 0; round < options.outer_rounds; ++round) {
    pairs = make_gyro_pairs(gyro, time_s, weights, p.bias, options.pairs);
    if (!pairs.error.empty()) {
      fail(GyroFitStatus::kInvalidInput, pairs.error, &result);
      return result;
    }
    result.pairs = static_cast<std::int64_t>(pairs.pairs.size());
    result.rms_turn_deg = rms_turn_deg(pairs.pairs);
    if (result.pairs < options.min_pairs ||
        result.rms_turn_deg < options.min_rms_turn_deg) {
      fail(GyroFitStatus::kTooFewPairs, too_few_pairs(result, options), &result);
      return result;
    }
    input.pairs = &pairs.pairs;
    input.beta0 = p.bias;
    const MagnitudeQuadratic quadratic = magnitude_quadratic(input, p);
    input.sigma_m = std::sqrt(quadratic.cost0 / magnitude_weights.sum());
    input.sigma_r = rotation_rms(input, p);
    if (!(input.sigma_m > 0.0) || !(input.sigma_r > 0.0)) {
      fail(
          GyroFitStatus::kDegenerate,
          "the samples fit the start exactly: no noise to weigh the two kinds of rows by",
          &result);
      return result;
    }
    input.quadratic = &quadratic;
    summary = solve(input, options, round + 1 == options.outer_rounds, &p);
    input.quadratic = nullptr;  // the covariance below reads the rows
    result.iterations += static_cast<int>(summary.iterations.size()) - 1;
    if (summary.termination_type != ceres::CONVERGENCE) break;
  }
  judge(input, p, summary, options, &result);
  return result;
}

}  // namespace magcal::internal
