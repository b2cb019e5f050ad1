// Model selection. The likelihood and BIC are in docs/likelihood.md, the model error in
// docs/bound.md.
#include "model_selection.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "printf_string.h"
#include "robust_statistics.h"
#include "uncertainty.h"

namespace magcal::internal {
namespace {

// Noise sigma, outliers and the objective of a fitted ellipsoid (fit_model()).
void classify(const Eigen::Ref<const Eigen::Matrix3Xd>& raw, Loss loss,
              const RobustOptions& robust, ModelFit* result) {
  // Noise: a robust first guess, then the RMS of the samples within outlier_sigmas of it,
  // corrected for the fitted parameters.
  const double threshold = robust.outlier_sigmas * robust_sigma(result->distances);
  double sum_squares = 0.0;
  std::int64_t inliers = 0;
  result->outliers.clear();
  for (Eigen::Index i = 0; i < raw.cols(); ++i) {
    const double d = result->distances(i);
    if (std::abs(d) <= threshold) {
      sum_squares += d * d;
      ++inliers;
    } else if (loss != Loss::kNone) {
      result->outliers.push_back(static_cast<std::int64_t>(i));
    }
  }
  const int parameters = parameter_count(result->model);
  result->noise_sigma = std::sqrt(
      sum_squares / std::max<double>(1.0, static_cast<double>(inliers - parameters)));
}

}  // namespace

double loss_scale_from(const Eigen::VectorXd& distances, const Ellipsoid& ellipsoid,
                       const RobustOptions& robust) {
  const double scale = robust.loss_scale_sigmas * robust_sigma(distances);
  // Noise-free data: any positive scale keeps the loss quadratic on every sample.
  return scale > 0.0 ? scale : 1e-9 * std::cbrt(ellipsoid.shape.determinant());
}

ModelFit fit_model(const Eigen::Ref<const Eigen::Matrix3Xd>& raw, Model model,
                   const Ellipsoid& start, const FitOptions& options, double loss_scale,
                   const Eigen::VectorXd& weights) {
  const Loss loss = options.loss;
  ModelFit result;
  result.model = model;
  result.ellipsoid = start;
  result.weights = weights;
  const double n = static_cast<double>(raw.cols());
  double refined_weight = weights.sum();  // the total weight of the last refinement
  // Pass 0 uses every sample. Huber's influence is bounded but does not vanish: each
  // far outlier still pulls with the loss scale, and bursts pull coherently. So when
  // there are more samples beyond outlier_sigmas than Gaussian noise explains, pass 1
  // refits without them (a redescending, "skipped" Huber).
  for (int pass = 0; pass < 2; ++pass) {
    if (options.refine) {
      RefineOptions refine_options;
      refine_options.model = model;
      refine_options.loss = loss;
      refine_options.loss_scale = loss_scale;
      refine_options.max_iterations = options.max_iterations;
      refine_options.num_threads = options.num_threads;
      refine_options.verbose = options.verbose;
      refine_options.weights = &result.weights;
      refined_weight = result.weights.sum();
      result.refined = refine(raw, result.ellipsoid, refine_options);
      if (!result.refined.success) {
        result.status = FitStatus::kNoConvergence;
        result.message = result.refined.message;
        return result;
      }
      result.ellipsoid = result.refined.ellipsoid;
    }
    if (!project_all(raw, result.ellipsoid, &result.distances, &result.directions,
                     options.num_threads)) {
      result.status = FitStatus::kNotEllipsoid;
      result.message = "the fitted shape is not a valid ellipsoid";
      return result;
    }
    classify(raw, loss, options.robust, &result);
    const RobustOptions& robust = options.robust;
    const double expected_by_noise = robust.outlier_tail_probability * n;
    const bool excess = static_cast<double>(result.outliers.size()) >
                        robust.outlier_excess * expected_by_noise + robust.outlier_excess;
    if (pass == 1 || !options.refine || loss == Loss::kNone || !excess) break;
    for (std::int64_t index : result.outliers) result.weights(index) = 0.0;
  }
  // The outliers carry no weight in the uncertainty either (assess()).
  for (std::int64_t index : result.outliers) result.weights(index) = 0.0;
  // BIC of the weighted robust objective: W ln(2 cost / W) + k ln W with W the total
  // weight (N for time weighting). Without refinement the objective is the plain
  // weighted sum of squares.
  double cost = 0.0;
  if (options.refine) {
    cost = result.refined.final_cost;
  } else {
    cost = 0.5 * result.distances.cwiseAbs2().dot(result.weights);
  }
  const double total =
      std::max(1.0, options.refine ? refined_weight : result.weights.sum());
  const int parameters = parameter_count(model);
  result.bic = total * std::log(std::max(2.0 * cost / total, 1e-300)) +
               parameters * std::log(total);
  if (!std::isfinite(result.noise_sigma) || !std::isfinite(result.bic)) {
    result.status = FitStatus::kNoConvergence;
    result.message = "the fit produced non-finite residuals";
    return result;
  }
  result.ok = true;
  result.status = FitStatus::kOk;
  return result;
}

// Covariance of theta from white noise and the residual's structure, and the heading
// error it predicts over the attitudes of use.
void assess(const FitOptions& options, const HeadingContext& context, ModelFit* fit) {
  FittedSamples fitted;
  fitted.model = fit->model;
  fitted.ellipsoid = fit->ellipsoid;
  fitted.distances = &fit->distances;
  fitted.directions = &fit->directions;
  fitted.weights = &fit->weights;
  fit->structure =
      analyse_residuals(fitted, options.uncertainty, options.min_reciprocal_condition);
  fit->conditioned = fit->structure.conditioned;
  fit->reciprocal_condition = fit->structure.reciprocal_condition;
  if (fit->conditioned) {
    fit->theta_covariance =
        fit->structure.time_covariance + fit->structure.absorbed_covariance;
    fit->heading_forms = heading_error_forms(fit->ellipsoid, fit->directions, context);
    fit->heading = predict_heading_error(fit->heading_forms, fit->theta_covariance);
    fit->predicted_heading_error_deg = fit->heading.use_deg;
    fit->predicted_direction_error_deg =
        figure_deg(fit->heading_forms.direction, fit->theta_covariance);
    fit->predicted_noise_direction_deg =
        figure_deg(fit->heading_forms.direction, fit->structure.white_covariance);
  }
  if (!std::isfinite(fit->predicted_heading_error_deg) ||
      !std::isfinite(fit->predicted_direction_error_deg) ||
      !fit->theta_covariance.allFinite()) {
    fit->conditioned = false;
    fit->predicted_heading_error_deg = std::numeric_limits<double>::infinity();
    fit->predicted_direction_error_deg = std::numeric_limits<double>::infinity();
  }
}

Candidates fit_candidates(const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
                          const Ellipsoid& start, const FitOptions& options,
                          double loss_scale, bool estimate_scale,
                          const Eigen::VectorXd& weights) {
  const Model start_model =
      options.model == Model::kAuto ? Model::kSymmetric : options.model;
  Candidates candidates;
  candidates.weights = weights;
  std::vector<ModelFit>& fits = candidates.fits;
  fits.push_back(fit_model(raw, start_model, start, options, loss_scale, weights));
  if (estimate_scale && fits.back().ok) {
    const double rescaled = loss_scale_from(fits.back().distances, start, options.robust);
    if (std::abs(rescaled / loss_scale - 1.0) > options.robust.rescale_tolerance) {
      loss_scale = rescaled;
      const Ellipsoid restart = fits.back().ellipsoid;
      fits.back() = fit_model(raw, start_model, restart, options, loss_scale, weights);
    }
  }
  candidates.loss_scale = loss_scale;
  if (options.model == Model::kAuto && fits.back().ok) {
    // The simpler models, started from the symmetric fit projected onto them, with the
    // same loss scale so that their objectives (and BICs) compare.
    const Ellipsoid symmetric = fits.back().ellipsoid;
    for (Model model : {Model::kSphere, Model::kDiagonal}) {
      fits.push_back(fit_model(raw, model, symmetric, options, loss_scale, weights));
    }
  }
  return candidates;
}

Choice choose_model(const FitOptions& options, const HeadingContext& context,
                    std::vector<ModelFit>* fits) {
  std::vector<ModelFit*> ranked;
  for (ModelFit& candidate : *fits) {
    if (!candidate.ok) continue;
    assess(options, context, &candidate);
    ranked.push_back(&candidate);
  }
  Choice choice;
  if (ranked.empty()) return choice;
  std::sort(ranked.begin(), ranked.end(),
            [](const ModelFit* a, const ModelFit* b) { return a->bic < b->bic; });
  auto pinned = [&options](const ModelFit* fit) {
    return fit->conditioned &&
           fit->predicted_heading_error_deg <= options.max_heading_error_deg;
  };
  ModelFit* chosen = ranked.front();
  std::string fallback;
  if (options.model == Model::kAuto && !pinned(chosen)) {
    for (ModelFit* candidate : ranked) {
      if (pinned(candidate) &&
          parameter_count(candidate->model) < parameter_count(chosen->model)) {
        fallback = printf_string(
            "; the data cannot pin down the %s model (%s), fell back to %s",
            to_string(chosen->model),
            chosen->conditioned ? printf_string("predicted heading error %.2g deg",
                                                chosen->predicted_heading_error_deg)
                                      .c_str()
                                : "ill-conditioned",
            to_string(candidate->model));
        chosen = candidate;
        break;
      }
    }
  }
  choice.chosen = chosen;
  if (options.model == Model::kAuto) {
    std::string reason = "BIC:";
    for (const ModelFit* candidate : ranked) {
      reason += printf_string(" %s %.1f", to_string(candidate->model), candidate->bic);
    }
    choice.reason = reason + (fallback.empty() ? "; lowest chosen" : fallback);
  } else {
    choice.reason = "requested";
  }
  return choice;
}

const ModelFit* model_error_reference(const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
                                      const ModelFit& chosen,
                                      const Candidates& candidates,
                                      const FitOptions& options,
                                      const HeadingContext& context,
                                      std::vector<ModelFit>* references) {
  // The covariance sees only the noise in the restricted model's parameters, not that
  // the model may not represent the ellipsoid: compare with the largest larger model
  // the data pin down (symmetric, else diagonal for the sphere).
  if (options.model != Model::kAuto) {
    for (Model model : {Model::kSymmetric, Model::kDiagonal}) {
      if (parameter_count(model) <= parameter_count(chosen.model)) continue;
      references->push_back(fit_model(raw, model, chosen.ellipsoid, options,
                                      candidates.loss_scale, candidates.weights));
      if (references->back().ok) assess(options, context, &references->back());
      // The largest model pinned down is the reference: no need for a smaller one.
      if (references->back().ok && references->back().conditioned) break;
    }
  }
  const ModelFit* reference = nullptr;
  const std::vector<ModelFit>* larger = references;
  for (const std::vector<ModelFit>* set : {&candidates.fits, larger}) {
    for (const ModelFit& candidate : *set) {
      const int size = parameter_count(candidate.model);
      if (candidate.ok && candidate.conditioned && size > parameter_count(chosen.model) &&
          (reference == nullptr || size > parameter_count(reference->model))) {
        reference = &candidate;
      }
    }
  }
  return reference;
}

// Lack of fit of a restricted model, in degrees of heading (FitSummary::model_error_deg).
// The RMS direction difference between the restricted and a larger fit has two
// parts: the restriction's bias, and noise. For nested maximum-likelihood fits the noise
// in the difference has the covariance of the larger fit minus that of the smaller
// (Hausman), so its expected square is pred_larger^2 - pred_restricted^2; what the
// measured square exceeds that by is the bias squared.
double model_error_deg(const ModelFit& restricted, const ModelFit& larger) {
  const Calibration a = calibration_from(restricted.ellipsoid.centre,
                                         restricted.ellipsoid.shape, false, 0.0);
  const Calibration b =
      calibration_from(larger.ellipsoid.centre, larger.ellipsoid.shape, false, 0.0);
  const double difference = direction_error_deg(b, a);
  const double noise_square = std::max(
      0.0, larger.predicted_noise_direction_deg * larger.predicted_noise_direction_deg -
               restricted.predicted_noise_direction_deg *
                   restricted.predicted_noise_direction_deg);
  return std::sqrt(std::max(0.0, difference * difference - noise_square));
}

}  // namespace magcal::internal
