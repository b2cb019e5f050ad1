// fit(), the pipeline: validate -> algebraic start -> loss scale -> candidate models ->
// model choice -> calibration -> coverage -> uncertainty and model error -> acceptance;
// then, when readings were clipped, the same without them. Each stage's file says what
// it does: algebraic_fit.h (start), model_selection.h, acceptance.h, saturation.h.
#include "magcal/fit.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "acceptance.h"
#include "algebraic_fit.h"
#include "direction_balance.h"
#include "ellipsoid.h"
#include "gravity_choice.h"
#include "gyro_choice.h"
#include "heading_error.h"
#include "heading_setup.h"
#include "model_selection.h"
#include "nonlinearity_guard.h"
#include "printf_string.h"
#include "saturation.h"
#include "uncertainty.h"

namespace magcal {
namespace {

FitSummary failure(FitSummary summary, FitStatus status, std::string message) {
  summary.status = status;
  summary.message = std::move(message);
  return summary;
}

// RMS of |m_i| - mean |m| and that as a percentage of the mean (FitSummary::rms_before).
void raw_spread(const Eigen::Ref<const Eigen::Matrix3Xd>& raw, FitSummary* summary) {
  double sum = 0.0, sum_squares = 0.0;
  for (Eigen::Index i = 0; i < raw.cols(); ++i) {
    const double magnitude = raw.col(i).norm();
    sum += magnitude;
    sum_squares += magnitude * magnitude;
  }
  const double n = static_cast<double>(raw.cols());
  const double mean = sum / n;
  summary->rms_before = std::sqrt(std::max(0.0, sum_squares / n - mean * mean));
  summary->rms_before_percent = mean > 0.0 ? 100.0 * summary->rms_before / mean : 0.0;
}

// The chosen model's figures: model, reason, noise, outliers, solver.
void describe_choice(const internal::Choice& choice, const FitOptions& options,
                     FitSummary* summary) {
  const internal::ModelFit& chosen = *choice.chosen;
  summary->model = chosen.model;
  summary->model_reason = choice.reason;
  summary->noise_sigma = chosen.noise_sigma;
  summary->outlier_indices = chosen.outliers;
  if (options.refine) {
    summary->iterations = chosen.refined.iterations;
    summary->termination = chosen.refined.termination;
    summary->solver_report = chosen.refined.report;
  } else {
    summary->termination = "ALGEBRAIC";
    summary->solver_report = "algebraic fit only (refine = false)";
  }
}

// Calibration W = F M^-1 of the chosen ellipsoid (F given, or det(M)^(1/3) so that
// det W = 1), its units, and the RMS of |h_i| - F it leaves.
void build_calibration(const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
                       const internal::Ellipsoid& ellipsoid, const FitOptions& options,
                       FitSummary* summary) {
  Calibration& calibration = summary->calibration;
  calibration = internal::calibration_from(ellipsoid.centre, ellipsoid.shape,
                                           options.field_strength.has_value(),
                                           options.field_strength.value_or(0.0));
  calibration.raw_units = options.raw_units;
  calibration.field_units =
      options.field_strength.has_value() ? options.field_units : options.raw_units;
  const double field = calibration.field_strength;
  double sum_squares = 0.0;
  for (Eigen::Index i = 0; i < raw.cols(); ++i) {
    const double r = calibration.apply(raw.col(i)).norm() - field;
    sum_squares += r * r;
  }
  summary->rms_after = std::sqrt(sum_squares / static_cast<double>(raw.cols()));
  summary->rms_after_percent = 100.0 * summary->rms_after / field;
}

// The heading figures that white noise alone predicts for a fit.
internal::HeadingErrorPrediction noise_heading(const internal::ModelFit& fit) {
  return internal::predict_heading_error(fit.heading_forms,
                                         fit.structure.white_covariance);
}

// sqrt(max(0, a^2 - b^2)): what a figure adds to its white-noise part.
double beyond(double a, double b) { return std::sqrt(std::max(0.0, a * a - b * b)); }

// The covariance of the calibration and the predicted heading figures of the chosen
// model. For the sphere and diagonal models the figures are rebuilt against the largest
// larger model the data pin down (the reference): the restricted model's own noise, the
// residual structure beyond the reference (the reference's figures less its noise part:
// the restricted model's residual also holds the distortion it cannot represent, which
// is counted once, as the model error), and the model error (converted to heading at the
// inclination used, since it is a field-direction bias), in quadrature. Returns whether
// a restricted model found that reference (true for symmetric).
bool assess_uncertainty(const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
                        const internal::ModelFit& chosen,
                        const internal::Candidates& candidates,
                        const internal::HeadingSetup& setup, const FitOptions& options,
                        FitSummary* summary) {
  summary->covariance = internal::calibration_covariance(
      chosen.ellipsoid.shape, chosen.theta_covariance, options.field_strength.has_value(),
      summary->calibration.field_strength);
  summary->predicted_heading_error_deg = chosen.heading.use_deg;
  summary->predicted_heading_error_visited_deg = chosen.heading.visited_deg;
  summary->predicted_heading_error_sphere_deg = chosen.heading.sphere_deg;
  summary->predicted_direction_error_deg = chosen.predicted_direction_error_deg;
  summary->predicted_direction_error_noise_deg = chosen.predicted_noise_direction_deg;
  const internal::HeadingErrorPrediction chosen_noise = noise_heading(chosen);
  summary->predicted_heading_error_noise_deg = chosen_noise.use_deg;
  const internal::ResidualStructure& structure = chosen.structure;
  summary->white_noise_sigma = structure.white_sigma;
  summary->structured_residual = beyond(structure.residual_sigma, structure.white_sigma);
  summary->residual_correlation_samples = structure.correlation_samples;
  summary->time_correlated_structure = structure.time_correlated;
  summary->repeatable_structure = structure.repeatable;
  if (chosen.model == Model::kSymmetric) return true;
  std::vector<internal::ModelFit> references;
  const internal::ModelFit* reference = internal::model_error_reference(
      raw, chosen, candidates, options, setup.context(), &references);
  if (reference == nullptr) return false;
  summary->model_error_deg = internal::model_error_deg(chosen, *reference);
  constexpr double kRadiansPerDegree = 3.14159265358979323846 / 180.0;
  const double to_heading =
      1.0 / (std::sqrt(2.0) *
             std::max(0.05, std::cos(setup.inclination_deg() * kRadiansPerDegree)));
  const double model_heading = to_heading * summary->model_error_deg;
  const internal::HeadingErrorPrediction reference_noise = noise_heading(*reference);
  const auto rebuilt = [&](double own_noise, double reference_figure,
                           double reference_noise_figure, double model) {
    const double structured = beyond(reference_figure, reference_noise_figure);
    return std::sqrt(own_noise * own_noise + structured * structured + model * model);
  };
  summary->predicted_heading_error_deg =
      rebuilt(chosen_noise.use_deg, reference->heading.use_deg, reference_noise.use_deg,
              model_heading);
  summary->predicted_heading_error_visited_deg =
      rebuilt(chosen_noise.visited_deg, reference->heading.visited_deg,
              reference_noise.visited_deg, model_heading);
  summary->predicted_heading_error_sphere_deg =
      rebuilt(chosen_noise.sphere_deg, reference->heading.sphere_deg,
              reference_noise.sphere_deg, model_heading);
  summary->predicted_direction_error_deg = rebuilt(
      chosen.predicted_noise_direction_deg, reference->predicted_direction_error_deg,
      reference->predicted_noise_direction_deg, summary->model_error_deg);
  return true;
}

// The coverage of the raw samples' directions about the centre of their algebraic sphere
// fit or, when that fails or finds no weak axis, about their robust centre. A patch of
// directions (a short pan, a cap) has its robust centre inside the patch, where the
// directions seem to spread all round; the sphere through it sees that they barely
// change. A single circle's sphere centre lies on its axis (wherever along it): about
// it the directions still form one circle.
Coverage failure_coverage(const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
                          const FitOptions& options) {
  const internal::AlgebraicFit sphere = internal::algebraic_fit(raw, Model::kSphere);
  if (sphere.status == FitStatus::kOk) {
    Coverage about_sphere =
        compute_coverage(raw.colwise() - sphere.centre, options.coverage);
    if (!about_sphere.weak_axes.empty()) return about_sphere;
  }
  return compute_raw_coverage(raw, options.coverage);
}

// A failure of a stage before the verdict, led by what the coverage of the raw samples
// says when it finds a weak rotation axis: a log turned about one axis only fails for
// that reason, whatever stage notices it first. Computed here, on failure only.
FitSummary diagnosed_failure(FitSummary summary, FitStatus status,
                             const std::string& message,
                             const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
                             const FitOptions& options) {
  const Coverage raw_coverage = failure_coverage(raw, options);
  if (raw_coverage.hints.empty() || raw_coverage.weak_axes.empty()) {
    return failure(std::move(summary), status, message);
  }
  return failure(
      std::move(summary), status,
      internal::printf_string("coverage %.0f %%: %s; %s", 100.0 * raw_coverage.fraction,
                              raw_coverage.hints.front().c_str(), message.c_str()));
}

// What one projection of the samples onto the start gives: each sample's weight
// (direction balance, or 1) from its direction, the directions' weak axes (for the
// heading setup's sweep axis) and the distances (for the loss scale).
struct StartProjection {
  Eigen::VectorXd weights;
  Coverage coverage;  // weak axes only: no cell counts
  Eigen::VectorXd distances;
};

StartProjection project_start(const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
                              const internal::Ellipsoid& start,
                              const FitOptions& options) {
  StartProjection out;
  Eigen::Matrix3Xd directions;
  internal::project_all(raw, start, &out.distances, &directions, options.num_threads);
  find_weak_axes(directions, options.coverage, &out.coverage);
  out.weights = options.weighting == Weighting::kTime
                    ? Eigen::VectorXd::Ones(raw.cols())
                    : internal::direction_balance_weights(directions, options.balance);
  return out;
}

// (sum w)^2 / sum w^2: how many equally weighted samples the weights are worth.
double effective_samples(const Eigen::VectorXd& weights) {
  const double squares = weights.squaredNorm();
  return squares > 0.0 ? weights.sum() * weights.sum() / squares : 0.0;
}

FitSummary fit_once(const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
                    const internal::InertialSamples& inertial,
                    const FitOptions& options) {
  FitSummary summary;
  summary.model = options.model;
  summary.weighting = options.weighting;
  std::string message;
  if (!options.Validate(&message)) {
    return failure(std::move(summary), FitStatus::kInvalidOptions,
                   "invalid options: " + message);
  }
  summary.samples_used = raw.cols();
  const FitStatus degenerate = internal::check_degenerate(
      raw, options.min_samples, &message, &summary.offending_sample);
  if (degenerate != FitStatus::kOk) {
    return failure(std::move(summary), degenerate, message);
  }
  raw_spread(raw, &summary);
  // Algebraic start: the symmetric quadric also serves the simpler models (they are
  // projected onto it), unless the user asked for one of them explicitly.
  const Model start_model =
      options.model == Model::kAuto ? Model::kSymmetric : options.model;
  const internal::AlgebraicFit start =
      internal::algebraic_start(raw, start_model, options);
  if (start.status != FitStatus::kOk) {
    return diagnosed_failure(std::move(summary), start.status, start.message, raw,
                             options);
  }

  // Weights, the attitudes of use, and the loss scale: given, or estimated from the
  // orthogonal distances to the algebraic fit (and re-estimated after the robust fit,
  // fit_candidates()).
  const StartProjection projection = project_start(raw, start, options);
  const Eigen::VectorXd& weights = projection.weights;
  summary.effective_samples = effective_samples(weights);
  const internal::HeadingSetup setup(raw, start, projection.coverage, inertial, options);
  double loss_scale = options.loss_scale;
  const bool estimate_scale = options.loss != Loss::kNone && !(loss_scale > 0.0);
  if (estimate_scale) {
    loss_scale = internal::loss_scale_from(projection.distances, start, options.robust);
  }

  internal::Candidates candidates =
      internal::fit_candidates(raw, start, options, loss_scale, estimate_scale, weights);
  summary.loss_scale = options.loss == Loss::kNone ? 0.0 : candidates.loss_scale;
  const internal::Choice choice =
      internal::choose_model(options, setup.context(), &candidates.fits);
  if (choice.chosen == nullptr) {
    const internal::ModelFit& first = candidates.fits.front();
    return diagnosed_failure(std::move(summary), first.status, first.message, raw,
                             options);
  }
  internal::ModelFit& chosen = *choice.chosen;
  describe_choice(choice, options, &summary);
  summary.heading_envelope = setup.envelope();
  summary.level_sweep_possible = setup.level_sweep_possible();
  summary.inclination_deg = setup.inclination_deg();
  summary.inclination_source = setup.inclination_source();
  summary.static_samples = setup.static_samples();
  if (!setup.warning().empty()) summary.warnings.push_back(setup.warning());

  build_calibration(raw, chosen.ellipsoid, options, &summary);
  if (!internal::check_calibration(&summary)) return summary;

  // Coverage of the calibrated directions. The closest-point direction u* is the
  // calibrated direction (h = F M^-1 (b + M u* - b) = F u*); outliers left out.
  for (std::int64_t index : chosen.outliers) chosen.directions.col(index).setZero();
  summary.coverage = compute_coverage(chosen.directions, options.coverage);

  const bool has_reference =
      chosen.conditioned &&
      assess_uncertainty(raw, chosen, candidates, setup, options, &summary);
  if (has_reference && internal::should_check_stability(chosen, options)) {
    const internal::StabilityCheck check =
        internal::check_stability(raw, chosen, candidates.loss_scale, options);
    summary.stability_checked = check.checked;
    summary.refit_difference_deg = check.refit_difference_deg;
    summary.refit_predicted_deg = check.predicted_difference_deg;
    summary.refit_ratio = check.ratio;
  }
  return internal::accept(std::move(summary), chosen, has_reference, options);
}

// The columns `kept` of a 3 x N matrix, or an empty one when it is empty.
Eigen::Matrix3Xd columns_of(const Eigen::Matrix3Xd& matrix,
                            const std::vector<std::int64_t>& kept) {
  if (matrix.cols() == 0) return matrix;
  Eigen::Matrix3Xd out(3, static_cast<Eigen::Index>(kept.size()));
  for (std::size_t k = 0; k < kept.size(); ++k) {
    out.col(static_cast<Eigen::Index>(k)) = matrix.col(kept[k]);
  }
  return out;
}

FitSummary fit_with(const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
                    const internal::InertialSamples& inertial,
                    const FitOptions& options) {
  const FitSummary first = fit_once(raw, inertial, options);
  const internal::Saturation saturation =
      internal::find_saturation(raw, first, options.robust);
  if (saturation.clipped.empty()) return first;
  // The inertial readings of the kept samples, to stay aligned with them.
  const Eigen::Matrix3Xd accel = inertial.accel != nullptr
                                     ? columns_of(*inertial.accel, saturation.kept)
                                     : Eigen::Matrix3Xd();
  const Eigen::Matrix3Xd gyro = inertial.gyro != nullptr
                                    ? columns_of(*inertial.gyro, saturation.kept)
                                    : Eigen::Matrix3Xd();
  internal::InertialSamples kept = inertial;
  kept.accel = inertial.accel != nullptr ? &accel : nullptr;
  kept.gyro = inertial.gyro != nullptr ? &gyro : nullptr;
  FitSummary refit = fit_once(saturation.unclipped, kept, options);
  internal::report_saturation(saturation, &refit);
  return refit;
}

}  // namespace

FitSummary fit(const Eigen::Ref<const Eigen::Matrix3Xd>& raw, const FitOptions& options) {
  return fit_with(raw, internal::InertialSamples(), options);
}

FitSummary fit(const Samples& samples, const FitOptions& options) {
  FitOptions with_units = options;
  if (with_units.raw_units.empty()) with_units.raw_units = samples.units;
  internal::InertialSamples inertial;
  if (options.accelerometer.use && samples.has_accel() &&
      samples.accel.cols() == samples.raw.cols()) {
    inertial.accel = &samples.accel;
    if (samples.has_gyro() && samples.gyro.cols() == samples.raw.cols()) {
      inertial.gyro = &samples.gyro;
      inertial.gyro_to_radps = internal::gyro_to_radps(samples.gyro_units);
    }
  }
  FitSummary summary = fit_with(samples.raw, inertial, with_units);
  if (inertial.accel != nullptr) {
    summary = internal::choose_with_gravity(samples.raw, inertial, samples.accel_units,
                                            with_units, std::move(summary));
  }
  if (!options.gyroscope.use || !samples.has_gyro() ||
      samples.gyro.cols() != samples.raw.cols()) {
    return summary;
  }
  const double to_radps = internal::gyro_to_radps(samples.gyro_units);
  if (samples.time_s.size() != static_cast<std::size_t>(samples.raw.cols()) ||
      !(to_radps > 0.0)) {
    summary.gyroscope.attempted = true;
    summary.gyroscope.reason =
        samples.time_s.empty()
            ? "not used: the log has no time column (t, time, t_s, time_ms...)"
            : "not used: the gyroscope's unit is not known (name it in the column, e.g. "
              "gyr_x_dps or gyr_x_radps)";
    return summary;
  }
  return internal::choose_with_gyro(samples.raw, to_radps * samples.gyro, samples.time_s,
                                    with_units, std::move(summary));
}

}  // namespace magcal
