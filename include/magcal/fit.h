// Fitting a calibration (see calibration.h for the model h = W (m - b)).
//
// Pipeline: algebraic ellipsoid fit (linear least squares on normalised data) ->
// maximum-likelihood geometric refinement in raw space (Ceres, orthogonal distance of
// each raw sample to the ellipsoid, robust loss) -> model choice -> parameter covariance
// -> predicted heading error and coverage -> accept or refuse.
//
// fit() never throws for bad data: every failure is a FitStatus with a message a user
// can act on, and then `calibration` must not be used.
#ifndef MAGCAL_FIT_H_
#define MAGCAL_FIT_H_

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "magcal/calibration.h"
#include "magcal/coverage.h"

namespace magcal {

enum class Model {
  kSphere,     // offset and radius: W = I (hard iron only). 4 parameters.
  kDiagonal,   // offset and axis-aligned scale (the thesis's method). 6 parameters.
  kSymmetric,  // offset and full symmetric W. 9 parameters.
  kAuto,       // choose among the above by BIC, with a conditioning guard.
};

enum class Loss {
  kNone,    // plain least squares
  kHuber,   // quadratic inside loss_scale, linear outside
  kCauchy,  // log(1 + (r/scale)^2): strongest downweighting of far outliers
};

const char* to_string(Model model);
const char* to_string(Loss loss);
// Parse "sphere", "diagonal", "symmetric", "auto" / "none", "huber", "cauchy".
bool parse_model(const std::string& text, Model* model);
bool parse_loss(const std::string& text, Loss* loss);

struct FitOptions {
  // The symmetric model is the one that represents a rotated, skewed ellipsoid.
  Model model = Model::kSymmetric;
  // Huber keeps full efficiency on Gaussian noise and bounds the pull of outlier bursts.
  Loss loss = Loss::kHuber;
  // Robust loss scale in the input's units. <= 0: 2 x the noise sigma estimated robustly
  // (1.4826 x the median distance) from the algebraic fit, re-estimated after the robust
  // fit (Huber at 2 sigma loses about 1 % of variance on clean data).
  double loss_scale = 0.0;
  // Local field strength in the units the user wants h in (e.g. 48.5 uT), between
  // 1e-20 and 1e20 (any unit; outside, |h|^2 would leave double range). Unset: W is
  // normalised to det(W) = 1 and field_strength is the fitted radius in raw units.
  std::optional<double> field_strength;
  // Refuse when the predicted RMS heading error exceeds this, in degrees. 1 degree is
  // the accuracy a consumer-grade compass is expected to reach.
  double max_heading_error_deg = 1.0;
  // Refuse (kIllConditioned) when fewer than this fraction of the coverage cells hold
  // calibrated samples. The predicted heading error assumes the ellipsoid model holds
  // exactly in directions never visited; below half the sphere the calibration is mostly
  // extrapolation, where any unmodelled error (temperature drift, a field that moves with
  // the sensor) grows unchecked. 0.5: a 120 degree cap covers about 35 % of the cells and
  // a flat +-20 degree sweep about 32 % (both refused); an upper hemisphere at 60 degrees
  // inclination about 80 %.
  double min_coverage = 0.5;
  // Fewest samples accepted. 10 = 9 parameters + 1.
  std::int64_t min_samples = 10;
  // Refine with Ceres. false returns the algebraic fit (for comparison and tests).
  bool refine = true;
  // Ceres iteration cap. Levenberg-Marquardt from the algebraic start converges in
  // under 20 iterations on every scenario in the test suites; 100 leaves a wide margin.
  int max_iterations = 100;
  // Reject a model whose information matrix has a reciprocal condition number below
  // this (after scaling to unit parameters). 1e-10: well above double round-off (1e-16
  // times the condition growth of the Schur complement), far below any real data set.
  double min_reciprocal_condition = 1e-10;
  // Include the optimiser's full report in FitSummary::solver_report.
  bool verbose = false;

  bool Validate(std::string* error) const;
};

enum class FitStatus {
  kOk,                    // calibration usable
  kInvalidOptions,        // FitOptions::Validate failed
  kTooFewSamples,         // fewer than min_samples
  kDegenerate,            // identical, collinear, coplanar samples, static noise, or
                          // values no magnetometer reads (non-finite, out of range)
  kNotEllipsoid,          // the fitted quadric is not an ellipsoid
  kNoConvergence,         // the refinement failed or produced non-finite numbers
  kIllConditioned,        // the data cannot pin down the model's parameters
  kHeadingErrorTooLarge,  // predicted heading error above max_heading_error_deg
};

const char* to_string(FitStatus status);

struct FitSummary {
  FitStatus status = FitStatus::kNoConvergence;
  // One or two sentences a user can act on, e.g. "coverage 31 %: rotate about the X
  // axis".
  std::string message;
  // The sample (column of the input) a refusal is about, e.g. one whose magnitude no
  // magnetometer reads; -1 when the refusal is about the data as a whole.
  std::int64_t offending_sample = -1;

  // Valid only when status == kOk (also filled, for diagnosis, for kHeadingErrorTooLarge
  // and kIllConditioned; never use it then).
  Calibration calibration;

  Model model = Model::kSymmetric;  // model used
  std::string model_reason;  // why (e.g. "BIC: symmetric 120.3 below diagonal 980.1")
  std::int64_t samples_used = 0;

  // RMS of |m_i| - mean |m| (raw magnitudes' spread), input units and % of that mean.
  double rms_before = 0.0;
  double rms_before_percent = 0.0;
  // RMS of |h_i| - field_strength after calibration, calibrated units and % of field.
  double rms_after = 0.0;
  double rms_after_percent = 0.0;
  // Noise sigma estimated from the geometric residuals, input units.
  double noise_sigma = 0.0;

  // Outliers (robust losses only): samples farther than 4 noise sigmas from the fitted
  // ellipsoid, as column indices into the input. When there are more than Gaussian noise
  // explains, they are left out of the final fit. loss_scale: the scale used (input
  // units; 0 for Loss::kNone).
  std::vector<std::int64_t> outlier_indices;
  double loss_scale = 0.0;

  // Saturation: samples at an axis's extreme value that lie inside the fitted ellipsoid,
  // i.e. readings clipped at the sensor's range (a magnet or iron too close, or the
  // range set too small). They are left out and the model refitted; the coverage and
  // the predicted heading error then describe what the clipping left. Column indices
  // into the input, and a description such as "x at 4912 (945 samples)".
  std::vector<std::int64_t> saturated_indices;
  std::string saturation;

  // Solver.
  int iterations = 0;
  std::string termination;    // e.g. "CONVERGENCE"
  std::string solver_report;  // Ceres' brief report (full report when verbose)

  // Covariance of the 9 parameters (b_x, b_y, b_z, W_xx, W_xy, W_xz, W_yy, W_yz, W_zz),
  // in the units of b and W, from the Schur complement of the information matrix with the
  // latent directions as nuisance, times the estimated noise variance. For the sphere and
  // diagonal models the fixed entries have zero variance.
  Eigen::Matrix<double, 9, 9> covariance = Eigen::Matrix<double, 9, 9>::Zero();
  // Predicted RMS heading error over the sphere of field directions, degrees: the noise
  // in the parameters and, for the sphere and diagonal models, model_error_deg.
  double predicted_heading_error_deg = 0.0;
  // The heading error a restricted model (sphere, diagonal) adds because it cannot
  // represent the ellipsoid the data lie on: the RMS direction difference from the
  // largest larger model the data pin down (symmetric, else diagonal), less what noise
  // explains of it (docs/bound.md). 0 for symmetric.
  double model_error_deg = 0.0;

  Coverage coverage;

  bool ok() const { return status == FitStatus::kOk; }
  // A few lines for a terminal: status, model, RMS before/after, heading error, coverage.
  std::string BriefReport() const;
};

// Fits a calibration to raw samples (3 x N, input units).
FitSummary fit(const Eigen::Ref<const Eigen::Matrix3Xd>& raw, const FitOptions& options);

}  // namespace magcal

#endif  // MAGCAL_FIT_H_
