// Model selection, the middle of fit(): refine the candidate models from the algebraic
// start, estimate each one's noise, outliers, BIC and uncertainty, choose one, and
// measure what a restricted model (sphere, diagonal) cannot represent (model error).
#ifndef MAGCAL_SRC_MODEL_SELECTION_H_
#define MAGCAL_SRC_MODEL_SELECTION_H_

#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "ellipsoid.h"
#include "heading_error.h"
#include "magcal/fit.h"
#include "refine.h"
#include "residual_structure.h"

namespace magcal::internal {

// One model refined: the ellipsoid, the closest-point directions and distances, and
// the figures the summary and the model choice need.
struct ModelFit {
  Model model = Model::kSymmetric;
  bool ok = false;
  FitStatus status = FitStatus::kNoConvergence;
  std::string message;
  Ellipsoid ellipsoid;
  RefineResult refined;
  Eigen::VectorXd distances;    // signed distance of each sample, raw units
  Eigen::Matrix3Xd directions;  // u* of each sample
  double noise_sigma = 0.0;     // from the inliers' residuals
  std::vector<std::int64_t> outliers;
  // The weight each sample had in the final pass: the balance's, 0 for an outlier.
  Eigen::VectorXd weights;
  double bic = 0.0;
  // Uncertainty (assess()).
  bool conditioned = false;
  double reciprocal_condition = 0.0;
  ResidualStructure structure;
  // Covariance of theta: white noise, time-correlated and absorbed repeatable structure.
  Matrix9d theta_covariance = Matrix9d::Zero();
  HeadingErrorForms heading_forms;  // the heading figures' forms (assess())
  HeadingErrorPrediction heading;
  // Heading error over the attitudes of use (heading.use_deg), 3-D direction error over
  // the sphere, and the latter from white noise alone (for the model error's Hausman
  // term, which holds for noise).
  double predicted_heading_error_deg = std::numeric_limits<double>::infinity();
  double predicted_direction_error_deg = std::numeric_limits<double>::infinity();
  double predicted_noise_direction_deg = std::numeric_limits<double>::infinity();
};

// The robust loss's scale for signed distances to an ellipsoid (raw units):
// robust.loss_scale_sigmas times their robust sigma; on noise-free data, where that is 0,
// 1e-9 of the ellipsoid's radius, which keeps the loss quadratic on every sample.
double loss_scale_from(const Eigen::VectorXd& distances, const Ellipsoid& ellipsoid,
                       const RobustOptions& robust);

// `model` refined from `start` with options.loss at `loss_scale` (raw units) and a
// weight per sample (`weights`, N, the direction balance or 1), then classified: noise
// sigma, outliers, BIC; refitted once without the outliers when there are more than
// Gaussian noise explains. !ok with a status and message on failure.
ModelFit fit_model(const Eigen::Ref<const Eigen::Matrix3Xd>& raw, Model model,
                   const Ellipsoid& start, const FitOptions& options, double loss_scale,
                   const Eigen::VectorXd& weights);

// Covariance of theta for fit->model (white noise and the residual's structure,
// residual_structure.h) and the heading error it predicts over the attitudes the
// context gives (heading_error.h); fills the uncertainty fields of *fit.
// Precondition: fit->ok.
void assess(const FitOptions& options, const HeadingContext& context, ModelFit* fit);

// The candidate models, all fitted with one loss scale so that their BICs compare.
struct Candidates {
  std::vector<ModelFit> fits;  // the requested model (symmetric for kAuto) first
  double loss_scale = 0.0;     // raw units
  Eigen::VectorXd weights;     // the direction balance (or 1) every candidate used
};

// Fits the requested model (symmetric for kAuto) from `start` with `loss_scale`. When
// the scale was estimated (estimate_scale) and the fit re-estimates it more than
// robust.rescale_tolerance away, refits once with the new scale. With kAuto, then fits
// the sphere and diagonal models from the symmetric fit.
Candidates fit_candidates(const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
                          const Ellipsoid& start, const FitOptions& options,
                          double loss_scale, bool estimate_scale,
                          const Eigen::VectorXd& weights);

// The model chosen and why (FitSummary::model_reason).
struct Choice {
  ModelFit* chosen = nullptr;  // null when no candidate worked
  std::string reason;
};

// Assesses every candidate that worked and chooses by BIC, lowest first; with kAuto, a
// model the data cannot pin down (ill-conditioned, or predicted heading error above
// options.max_heading_error_deg) gives way to the next simpler one that they can.
Choice choose_model(const FitOptions& options, const HeadingContext& context,
                    std::vector<ModelFit>* fits);

// The larger model a restricted one (sphere, diagonal) is checked against: among the
// candidates and, when the user asked for one model, the larger models refitted from
// the chosen one into *references, the largest that the data pin down. Null when there
// is none. Precondition: chosen is not symmetric.
const ModelFit* model_error_reference(const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
                                      const ModelFit& chosen,
                                      const Candidates& candidates,
                                      const FitOptions& options,
                                      const HeadingContext& context,
                                      std::vector<ModelFit>* references);

// Lack of fit of a restricted model against a larger one, in degrees of field direction
// (FitSummary::model_error_deg): their RMS direction difference less what noise explains.
double model_error_deg(const ModelFit& restricted, const ModelFit& larger);

}  // namespace magcal::internal

#endif  // MAGCAL_SRC_MODEL_SELECTION_H_
