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
#include <string>
#include <vector>

#include "magcal/calibration.h"
#include "magcal/coverage.h"
#include "magcal/fit_options.h"  // FitOptions and its parts
#include "magcal/samples.h"

namespace magcal {

enum class FitStatus {
  kOk,                    // calibration usable
  kInvalidOptions,        // FitOptions::Validate failed
  kTooFewSamples,         // fewer than min_samples
  kDegenerate,            // identical, collinear, coplanar samples, static noise, or
                          // values no magnetometer reads (non-finite, out of range)
  kNotEllipsoid,          // the fitted quadric is not an ellipsoid
  kNoConvergence,         // the refinement failed or produced non-finite numbers
  kIllConditioned,        // the data cannot pin down the model's parameters (also an
                          // unstable fit, StabilityOptions)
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

  // Outliers (robust losses only): samples farther than robust.outlier_sigmas (4) noise
  // sigmas from the fitted ellipsoid, as column indices into the input. When there are
  // more than Gaussian noise explains, they are left out of the final fit. loss_scale:
  // the scale used (input units; 0 for Loss::kNone).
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
  // in the units of b and W: from white sensor noise (the Schur complement of the
  // weighted information, the latent directions eliminated), from structure correlated
  // in time (a block sandwich) and from structure repeatable over directions that the
  // ellipsoid absorbs (docs/bound.md). For the sphere and diagonal models the fixed
  // entries have zero variance.
  Eigen::Matrix<double, 9, 9> covariance = Eigen::Matrix<double, 9, 9>::Zero();

  // Predicted RMS compass heading error, degrees, over the attitudes of use: the one
  // max_heading_error_deg judges. heading_envelope says which attitudes those are.
  // It includes the parameters' uncertainty (white noise and structure) and, for the
  // sphere and diagonal models, model_error_deg.
  double predicted_heading_error_deg = 0.0;
  // The same over the field directions the log visited, and over the whole sphere of
  // field directions (vertical unknown). A sphere figure above max_heading_error_deg
  // warns (FitSummary::warnings) with the rotation hint.
  double predicted_heading_error_visited_deg = 0.0;
  double predicted_heading_error_sphere_deg = 0.0;
  // The part of predicted_heading_error_deg that white sensor noise alone explains.
  double predicted_heading_error_noise_deg = 0.0;
  // Predicted RMS angle of the calibrated field direction in 3-D over the sphere,
  // degrees (what the Cramer-Rao suites compare with the bound).
  double predicted_direction_error_deg = 0.0;
  // The part of predicted_direction_error_deg that white sensor noise alone explains (the
  // figure a fit that models white noise only, such as the firmware's, predicts).
  double predicted_direction_error_noise_deg = 0.0;
  // Which attitudes predicted_heading_error_deg is over.
  enum class HeadingEnvelope {
    kVertical,   // every heading at each tilt the log visited (accelerometer verticals)
    kSweepAxis,  // the sweep of a single-axis log, its axis taken as the vertical
    kSphere,     // every attitude: the log does not say how the device will be held
  };
  HeadingEnvelope heading_envelope = HeadingEnvelope::kSphere;
  // The log turned all round one axis, but its field came close to that axis, or it has
  // fewer than 100 samples, so that AttitudesOfUse::kAuto could not tell it from a cap or
  // a sparse sphere and took every attitude: with kLevel (--attitudes level) the verdict
  // would be over that sweep. The refusal says so.
  bool level_sweep_possible = false;
  // The inclination the heading figures use, degrees, and where it came from.
  enum class InclinationSource {
    kGiven,          // FitOptions::inclination_deg
    kAccelerometer,  // the angle between gravity and the field in the static samples
    kSweep,          // the angle of a single-axis sweep's directions to its axis
    kAssumed,        // kDefaultInclinationDeg
  };
  double inclination_deg = kDefaultInclinationDeg;
  InclinationSource inclination_source = InclinationSource::kAssumed;
  // Static accelerometer samples the verticals came from (0 without an accelerometer).
  std::int64_t static_samples = 0;
  // The weighting used, and the effective number of samples it left: (sum w)^2 / sum w^2.
  Weighting weighting = Weighting::kDirectionBalanced;
  double effective_samples = 0.0;
  // The residual's parts: white sensor noise sigma from second differences in time
  // (input units), the RMS beyond it (sqrt(noise_sigma^2 - white^2), input units), the
  // residual's correlation time in samples, and whether structure correlated in time or
  // repeatable over directions was found (each counted in proportion to its
  // significance, UncertaintyOptions::significance).
  double white_noise_sigma = 0.0;
  double structured_residual = 0.0;
  std::int64_t residual_correlation_samples = 0;
  bool time_correlated_structure = false;
  bool repeatable_structure = false;
  // The heading error a restricted model (sphere, diagonal) adds because it cannot
  // represent the ellipsoid the data lie on: the RMS direction difference from the
  // largest larger model the data pin down (symmetric, else diagonal), less what noise
  // explains of it (docs/bound.md), in degrees of field direction. 0 for symmetric.
  double model_error_deg = 0.0;

  // The nonlinearity guard (StabilityOptions): whether it ran (the data left the fit
  // weakly determined); the RMS heading difference over the attitudes of use between the
  // chosen model refitted on two interleaved subsets and what the first-order uncertainty
  // predicts for it (degrees); the ratio: their parameter difference in its predicted
  // standard deviations per free parameter (about 1; infinity when a refit failed). Above
  // max_refit_ratio the fit is unstable and its predicted heading error does not hold.
  bool stability_checked = false;
  double refit_difference_deg = 0.0;
  double refit_predicted_deg = 0.0;
  double refit_ratio = 0.0;

  Coverage coverage;

  // The accelerometer-aided fit (issue 13, docs/gravity.md "In fit()"): fit(const
  // Samples&) runs the joint maximum likelihood of the magnitude and the dip (the angle
  // between the field and gravity) on a log with an accelerometer, and keeps it when it
  // holds (its dip residual consistent with its noise) and predicts no worse than the
  // magnitude-only fit; the calibration then has its alignment R and dip.
  struct Gravity {
    bool attempted = false;  // the log had an accelerometer and it was not turned off
    bool used = false;       // the calibration is the joint fit's
    // The joint fit's verdict: "ok", "too few static samples", "dip inconsistent",
    // "degenerate", "no convergence", "poorly determined", "invalid input"; "" when not
    // attempted.
    std::string status;
    // Why the joint fit was used or not, one sentence.
    std::string reason;
    double dip_deg = 0.0;    // estimated, or the --inclination given
    bool dip_given = false;  // FitOptions::inclination_deg fixed it
    // Angle of R (magnetometer to accelerometer frame), degrees, and its 1-sigma RMS
    // bound sqrt(tr Cov(r)) from the joint covariance.
    double misalignment_deg = 0.0;
    double misalignment_sigma_deg = 0.0;
    // Mean squared dip residual in predicted standard deviations (1 for white noise as
    // modelled), and the limit above which the dip term is inconsistent.
    double dip_chi2 = 0.0;
    double dip_chi2_limit = 0.0;
    // Quasi-static samples of the joint fit (| |a| - g | < 0.05 m/s^2, a slow gyro).
    std::int64_t static_samples = 0;
    // The joint fit's predicted RMS heading error over the static samples' attitudes
    // (level use for a level log), degrees: white noise, the time-block sandwich of its
    // residuals and the magnitude-only fit's structured part, in quadrature; and its
    // white-noise part.
    double predicted_heading_error_deg = 0.0;
    double predicted_heading_error_noise_deg = 0.0;
  };
  Gravity gravity;

  // The gyroscope-aided fit (docs/gyroscope.md): fit(const Samples&) runs it on a log
  // with a gyroscope and a time column when the accelerometer-aided fit is not used, and
  // keeps it when it converged and agrees with the magnitude-only fit
  // (GyroscopeOptions::max_shift_ratio).
  struct Gyroscope {
    bool attempted = false;  // the log had a gyroscope and a time column, not turned off
    bool used = false;       // the calibration is the gyroscope-aided fit's
    // "ok", "too few pairs", "no convergence", "degenerate", "invalid input"; "" when
    // not run.
    std::string status;
    // Why it was used or not, one sentence.
    std::string reason;
    std::int64_t pairs = 0;  // sample pairs in the fit
    // The magnetometer's timing against the gyroscope, ms: its samples hold the field of
    // delay_ms after their time stamps (negative: before), and its 1-sigma.
    double delay_ms = 0.0;
    double delay_sigma_ms = 0.0;
    // The gyroscope's bias estimated, rad/s, in the log's gyroscope axes.
    Eigen::Vector3d bias_radps = Eigen::Vector3d::Zero();
    // RMS per axis of the pair residual (the calibrated field at the later sample less
    // the earlier one turned by the gyroscope), % of the field.
    double pair_residual_percent = 0.0;
    // RMS angle over the sphere between the field directions of this calibration and the
    // magnitude-only one, degrees, and the limit (max_shift_ratio x the magnitude-only
    // predicted_direction_error_deg).
    double shift_deg = 0.0;
    double shift_limit_deg = 0.0;
  };
  Gyroscope gyroscope;

  // Sentences about figures that miss a limit without a refusal: the whole-sphere heading
  // error above max_heading_error_deg (with the rotation hint); and, with
  // OnPoorQuality::kWarn, what a refusal would have said. Also appended to the message.
  std::vector<std::string> warnings;

  bool ok() const { return status == FitStatus::kOk; }
  // A few lines for a terminal: status, model, RMS before/after, heading error, coverage.
  std::string BriefReport() const;
};

// Fits a calibration to raw samples (3 x N, input units).
FitSummary fit(const Eigen::Ref<const Eigen::Matrix3Xd>& raw, const FitOptions& options);

// Fits a calibration to a log's samples: the magnetometer, and, when the log has them and
// options.accelerometer.use, the accelerometer and gyroscope, which tell the attitudes of
// use and the inclination the heading figures are for (AccelerometerOptions). Samples'
// units become the calibration's raw units when options.raw_units is empty.
FitSummary fit(const Samples& samples, const FitOptions& options);

const char* to_string(FitSummary::HeadingEnvelope envelope);
const char* to_string(FitSummary::InclinationSource source);

}  // namespace magcal

#endif  // MAGCAL_FIT_H_
