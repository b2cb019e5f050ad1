// What a fit's white-noise covariance misses, read from the structure of its residuals
// (docs/bound.md, "Structured residual").
//
// On synthetic data with an exact model the residuals are white sensor noise and the
// covariance sigma^2 I^-1 predicts the heading error. On real recordings the residual is
// several times the sensor noise and structured: the field varies over the volume the
// device moves through, disturbances are correlated in time, the sensor is not exactly
// an ellipsoid. Three parts are told apart here:
//  - white noise: sigma from second differences of the residual in time, where smooth
//    structure cancels;
//  - structure correlated in time (a disturbance, a drift): the scores summed over time
//    blocks give a block-sandwich covariance, which holds whatever the correlation within
//    a block;
//  - structure repeatable over directions: the covariance of the mean residual between
//    separate visits to one direction cell (visits further apart than twice the
//    residual's correlation time, so that a disturbance does not repeat between them).
//    The ellipsoid absorbs the degree-1 and degree-2 part of such structure into its
//    offset and shape, where no residual shows it; it is sized by assuming it is as large
//    as the part that stays visible.
#ifndef MAGCAL_SRC_RESIDUAL_STRUCTURE_H_
#define MAGCAL_SRC_RESIDUAL_STRUCTURE_H_

#include <Eigen/Core>

#include "ellipsoid.h"
#include "magcal/fit.h"

namespace magcal::internal {

// A fitted model's per-sample quantities, in the order the samples were logged.
struct FittedSamples {
  Model model = Model::kSymmetric;  // kSphere, kDiagonal or kSymmetric
  Ellipsoid ellipsoid;
  const Eigen::VectorXd* distances = nullptr;    // N signed distances, raw units
  const Eigen::Matrix3Xd* directions = nullptr;  // N closest-point directions u*
  const Eigen::VectorXd* weights = nullptr;      // N fit weights, 0 for an outlier
};

struct ResidualStructure {
  // White noise sigma (raw units) from second differences, and the weighted RMS of the
  // inliers' residuals (corrected for the fitted parameters).
  double white_sigma = 0.0;
  double residual_sigma = 0.0;
  // The residual is significantly larger than white noise: the sigma the white
  // covariance uses is white_sigma instead of residual_sigma.
  bool structured = false;
  // Covariance of theta (ellipsoid.h) from white noise: sigma^2 E (E' I_w E)^-1
  // (E' I_w2 E) (E' I_w E)^-1 E', the weighted least-squares sandwich (= sigma^2 I^-1
  // for unit weights).
  Matrix9d white_covariance = Matrix9d::Zero();
  // The block sandwich over time blocks, taken in proportion to its significance (none
  // below 1 standard error of its white-noise scatter, all from
  // UncertaintyOptions::significance up); the residual's white covariance otherwise.
  Matrix9d time_covariance = Matrix9d::Zero();
  bool time_correlated = false;
  // The residual's correlation time in samples (autocorrelation below 1/e).
  std::int64_t correlation_samples = 0;
  // Covariance of theta from the repeatable structure the model absorbs
  // (absorbed_theta_covariance() at repeatable_variance / 8, the "equal content"
  // assumption of docs/bound.md, projected onto the model's parameters).
  Matrix9d absorbed_covariance = Matrix9d::Zero();
  // Repeatable directional variance of the relative residual (|h| / F - 1), squared
  // relative units, over the cells visited at least twice, taken in proportion to its
  // significance as the time part is.
  double repeatable_variance = 0.0;
  int revisited_cells = 0;
  // The mean over revisited cells in standard errors (the significance test's statistic).
  double repeatable_t = 0.0;
  bool repeatable = false;
  // False when the reduced information was singular (the model is not pinned down);
  // then the covariances are zero and reciprocal_condition says how close it was.
  bool conditioned = false;
  double reciprocal_condition = 0.0;
};

// How much of a structure estimate to use, from its statistic z (in standard errors):
// none below 1, all from `significance` up, linear between. A ramp rather than a gate, so
// that the prediction, and a verdict taken from it, does not jump when a structure
// crosses the threshold from one log to the next; under white noise z exceeds 1 in 16 %
// of logs and then adds a fraction of a standard error, a few percent of the white part.
double ramp(double z, double significance);

// Analyses the residuals of a fit. Precondition: every pointer in `fit` is non-null and
// of the same length N >= 1; options.Validate() is true.
ResidualStructure analyse_residuals(const FittedSamples& fit,
                                    const UncertaintyOptions& options,
                                    double min_reciprocal_condition);

// Covariance of theta (ellipsoid.h) from structure the ellipsoid absorbs: degree-1 and
// degree-2 real spherical harmonics of the relative magnitude error |h| / F - 1, each
// coefficient of variance `per_coefficient`. A degree-1 term a.u moves the offset by
// M a; a degree-2 term u'Du turns the surface into {b + M (I + D) u}, whose symmetric
// shape is M + X with M X + X M = 2 M D M (to first order). Symmetric model.
Matrix9d absorbed_theta_covariance(const Eigen::Matrix3d& shape, double per_coefficient);

}  // namespace magcal::internal

#endif  // MAGCAL_SRC_RESIDUAL_STRUCTURE_H_
