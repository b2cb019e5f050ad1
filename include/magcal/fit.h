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
#include <algorithm>
#include <cstdint>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "magcal/calibration.h"
#include "magcal/coverage.h"
#include "magcal/samples.h"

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

// The robust statistics' thresholds: outliers, the loss scale, gross readings and
// saturation. Each is a number of noise sigmas, a ratio or a fraction; the defaults are
// what the test suites and the real logs were checked with.
struct RobustOptions {
  // A sample is an outlier beyond this many noise sigmas from the fitted ellipsoid.
  // 4: P(|z| > 4) = 6e-5, about one false alarm in 14,326 clean samples, while the Huber
  // loss at 2 sigma weights such a sample at most 2 / 4 = 0.5.
  double outlier_sigmas = 4.0;
  // P(|z| > outlier_sigmas) for Gaussian noise: the fraction of clean samples expected
  // beyond it (6.3e-5 at 4 sigmas). Change it with outlier_sigmas.
  double outlier_tail_probability = 6.3e-5;
  // The outliers are left out and the model refitted when their count exceeds this
  // multiple of the count noise explains, plus as many samples. 3: far outside the
  // Poisson scatter of the expected count.
  double outlier_excess = 3.0;
  // The estimated loss scale (FitOptions::loss_scale <= 0), in robust noise sigmas
  // (1.4826 x the median distance). 2: Huber at 2 sigma loses about 1 % efficiency on
  // Gaussian noise and bounds the pull of an outlier to 2 sigmas.
  double loss_scale_sigmas = 2.0;
  // Refit once when the loss scale re-estimated after the robust fit differs from the
  // one used by more than this fraction. 0.25: a 25 % change of a Huber scale changes
  // the estimator's efficiency by under 2 %, not worth another solve.
  double rescale_tolerance = 0.25;
  // The algebraic start is refused (kDegenerate, "the samples do not lie on an
  // ellipsoid") when the median distance of the samples from it exceeds this fraction of
  // its radius. 0.1: noise of 1 % of the field is a poor sensor, 10 % is a disturbed
  // field or a cloud of static noise.
  double max_median_relative_residual = 0.1;
  // The algebraic start is refitted without the samples beyond this many robust sigmas
  // of its relative residual, round after round until a round trims no new sample
  // (at most start_trim_rounds). 3: 0.3 % of Gaussian samples, while an outlier inside
  // the cloud that pulls the quartic residual stands out. 6 rounds: the trimmed fits
  // converge in 2 to 4 on 2 % of outliers of 3 to 10 times the field.
  double start_trim_sigmas = 3.0;
  int start_trim_rounds = 6;
  // Saturation: fewest samples sharing an axis's extreme value before they count as a
  // plateau that may be clipped. 10: fewer cannot be told from noise (clip_sigmas).
  int min_clipped_samples = 10;
  // A plateau counts as clipped when its median signed distance from the fitted
  // ellipsoid is below -clip_sigmas standard deviations of the median of its distances
  // (1.2533 sigma / sqrt(n)). 5: a false alarm rate of 3e-7 per axis end (at n = 10, a
  // median below -2 sigma; at n = 200, below -0.44 sigma).
  double clip_sigmas = 5.0;

  // True when the sigmas, ratios and the tolerance are positive and finite, the tail
  // probability and the residual fraction in (0, 1) and min_clipped_samples >= 1.
  bool Validate(std::string* error) const;
};

// What fit() does with a fitted, usable calibration whose quality figures miss the
// limits (coverage below min_coverage, predicted heading error above
// max_heading_error_deg).
enum class OnPoorQuality {
  kRefuse,  // refuse: kIllConditioned or kHeadingErrorTooLarge
  kWarn,    // report: kOk, with the refusal's sentence in FitSummary::warnings
};

// How the samples count in the fit (docs/bound.md, "Direction balance").
enum class Weighting {
  // Each region of the sphere of field directions counts about equally, however long
  // the device stayed there (BalanceOptions). With model error in the data (a field that
  // varies over the volume the device moves in, as in any lab or vehicle), time
  // weighting favours the directions where the device rested.
  kDirectionBalanced,
  // Every sample counts once: the plain maximum-likelihood fit, efficient when the only
  // error is white sensor noise.
  kTime,
};

const char* to_string(Weighting weighting);
// Parse "balanced", "time".
bool parse_weighting(const std::string& text, Weighting* weighting);

// The direction balance (Weighting::kDirectionBalanced): the calibrated directions of
// the algebraic start are binned into equal-area cells, and a cell that holds more than
// `cap` times the median count counts as `cap` median cells; every other sample keeps
// weight 1, so on evenly covered data the fit is the maximum-likelihood one.
struct BalanceOptions {
  // Equal-area cells. 1600, about 5 degrees across: fine enough to even out where a hand
  // lingers within a coverage cell (on the BROAD trials 1600 and 6400 cells give the same
  // fits, 100 cells half the gain).
  int cells = 1600;
  // A cell counts as at most this many median cells. 2: on evenly covered data a cell
  // exceeds twice the median count with Poisson probability under 0.5 % at any N, so the
  // fit keeps the white-noise efficiency; where the device lingered (tens of times the
  // median) it is brought down to about the rest.
  double cap = 2.0;
  // The median count is taken as at least this many samples. With few samples per cell
  // the median of Poisson counts is a coarse quantile (1 for 800 samples in 1600 cells)
  // and a cap of 2 x 1 would lower every cell that holds 3 by chance; from 4 up, a cell
  // passes cap x 4 = 8 by chance with probability under 2 % (Poisson, mean 4).
  double min_median_count = 4.0;

  // True when cells is in 1..10^6, cap and min_median_count finite and >= 1.
  bool Validate(std::string* error) const;
};

// How the predicted heading error takes in what white noise does not explain
// (docs/bound.md, "Structured residual").
struct UncertaintyOptions {
  // Time blocks of the block sandwich (structure correlated in time). 50: blocks long
  // enough to hold a disturbance's correlation (3 s at 100 Hz in a 143 s log), and enough
  // of them that under white noise the sandwich's size scatters by only
  // sqrt(2 / (50 - 9)) = 22 %.
  int time_blocks = 50;
  // Equal-area direction cells for the repeatability of the residual. 100 (the coverage
  // grid, about 20 degrees across): a cell is revisited in a normal calibration dance,
  // and structure finer than a cell averages out within it.
  int repeat_cells = 100;
  // Fewest revisited cells for the repeatability to be assessed. 10: below that the
  // standard error of the mean over cells is itself unreliable.
  int min_revisited_cells = 10;
  // A structure counts fully from this many standard errors of its white-noise scatter
  // (none below 1, linear between). 3: on an exact model the prediction then rises by
  // about 1 % on average.
  double significance = 3.0;

  // True when time_blocks >= 2, repeat_cells >= 1, min_revisited_cells >= 2 and
  // significance is positive and finite.
  bool Validate(std::string* error) const;
};

// The nonlinearity guard (docs/bound.md, "Nonlinearity guard"): where the data leave the
// fit weakly determined, the chosen model is refitted on two interleaved subsets of the
// samples, and the refits' parameter difference is compared with the covariance the
// first-order uncertainty predicts for it (FitSummary::refit_ratio).
struct StabilityOptions {
  // Refuse (kIllConditioned) when the refits differ by more than this many of their
  // predicted standard deviations per free parameter (FitSummary::refit_ratio). 3: where
  // the first-order uncertainty holds it is the root of a chi-square of k = 4-9 degrees
  // of freedom over k (at most 1.55 in 80 fits of the stability suites' motions), above
  // 3 with probability 3e-7 (k = 4); a spread 10 times the predicted one gives 4.4-15.
  double max_refit_ratio = 3.0;
  // The check runs when the reciprocal condition of the chosen model's information
  // (lambda_min / lambda_max after scaling each parameter to unit information: how
  // correlated the parameters are) is below this. 0.1: data covering the sphere give
  // 0.4 and leave no parameter combination weakly determined (the first-order
  // uncertainty is checked there by the Cramer-Rao suites); the upper hemisphere gives
  // 0.025, a flat sweep or a cap 1e-4. 1: always.
  double check_below_reciprocal_condition = 0.1;
  // Samples in each subset, at most (evenly spaced through the log). 1000: the refits
  // start from the fit and take a few milliseconds; a subset of that size is as
  // determined as a log of 2000, so the check stays close to the fit it judges.
  std::int64_t max_refit_samples = 1000;

  // True when max_refit_ratio >= 0, the reciprocal condition in [0, 1] and
  // max_refit_samples >= 10.
  bool Validate(std::string* error) const;
};

// The attitudes the verdict's heading figure is taken over (docs/bound.md, "Predicted
// heading error").
enum class AttitudesOfUse {
  // What the log says: each static sample's vertical (an accelerometer), else the sweep
  // of a log that turned about one axis with its field kept away from that axis (from
  // 100 samples, or a single circle: fewer cannot tell a sweep from a sparse sphere),
  // else every attitude.
  kAuto,
  // The device is used as the log turned it, about the axis its field directions spread
  // least along (a vehicle, a drone on the ground): that axis is the vertical even where
  // the field comes close to it, which kAuto cannot tell from a cap (inclination 60 deg
  // with +-20 deg of pitch and roll). Every azimuth about the axis must have been
  // visited; otherwise, and with an accelerometer, as kAuto.
  kLevel,
  // Every attitude, whatever the log: the whole sphere.
  kAny,
};

const char* to_string(AttitudesOfUse attitudes);
// Parse "auto", "level", "any".
bool parse_attitudes(const std::string& text, AttitudesOfUse* attitudes);

// Static samples of an accelerometer, whose reading is the vertical (FitSummary's
// heading figures; docs/bound.md, "Predicted heading error").
struct AccelerometerOptions {
  // fit(const Samples&) uses a log's accelerometer and gyroscope when it has them.
  bool use = true;
  // A sample is static when |a| is within this fraction of g (the median |a| of the
  // log, so any unit works). 0.03: a hand moving a board at 0.3 m/s^2 is still static to
  // 2 degrees of tilt.
  double static_tolerance = 0.03;
  // And, with a gyroscope, when its rate is below this (rad/s in the log's gyro units
  // converted; deg/s logs are converted). 0.2 rad/s: 11 deg/s, a slow turn.
  double static_rate_radps = 0.2;

  bool Validate(std::string* error) const;
};

// The inclination assumed when neither FitOptions::inclination_deg nor an accelerometer
// nor a single-axis sweep tells it: 60 degrees, mid-latitude Europe, North America and
// East Asia, where most users are. Give --inclination for another place: the heading
// error scales with 1 / cos(inclination).
inline constexpr double kDefaultInclinationDeg = 60.0;

struct FitOptions {
  // The symmetric model is the one that represents a rotated, skewed ellipsoid.
  Model model = Model::kSymmetric;
  // Huber keeps full efficiency on Gaussian noise and bounds the pull of outlier bursts.
  Loss loss = Loss::kHuber;
  // Robust loss scale in the input's units. <= 0: robust.loss_scale_sigmas (2) x the
  // noise sigma estimated robustly (1.4826 x the median distance) from the algebraic fit,
  // re-estimated after the robust fit (Huber at 2 sigma loses about 1 % of efficiency
  // on clean data).
  double loss_scale = 0.0;
  // Local field strength in the units the user wants h in (e.g. 48.5 uT), between
  // 1e-20 and 1e20 (any unit; outside, |h|^2 would leave double range). Unset: W is
  // normalised to det(W) = 1 and field_strength is the fitted radius in raw units.
  std::optional<double> field_strength;
  // Units of the raw samples (e.g. "uT", "counts"; "" when unknown), copied into
  // Calibration::raw_units so that the calibration says what it applies to.
  std::string raw_units;
  // Units of field_strength (e.g. "uT"), copied into Calibration::field_units when
  // field_strength is given; without it the calibrated values stay in raw_units
  // (det W = 1), and so does Calibration::field_units.
  std::string field_units;
  // Refuse when the predicted RMS heading error over the attitudes of use exceeds this,
  // in degrees. 2: the prediction counts the residual's structure (a field that changes
  // with time or position), and a good calibration of a MEMS magnetometer in a room
  // (the BROAD trials under optical truth) is 1-2 deg; a tighter limit refuses it.
  double max_heading_error_deg = 2.0;
  // Refuse (kIllConditioned) when fewer than this fraction of the coverage cells hold
  // calibrated samples. 0: off. The verdict comes from the predicted heading error over
  // the attitudes of use, which already accounts for directions never visited (a flat
  // +-20 degree sweep covers about 32 % of the cells and calibrates a vehicle well); this
  // is for a user who wants a coverage rule on top.
  double min_coverage = 0.0;
  // Refuse a fit that misses min_coverage or max_heading_error_deg (kRefuse), or return
  // it as kOk with warnings (kWarn: live figures while logging, where the user is still
  // turning the device). Invalid data, a model the data cannot pin down and a failed
  // solve are refused either way.
  OnPoorQuality on_poor_quality = OnPoorQuality::kRefuse;
  // The coverage grid and hints (coverage.h); FitSummary::coverage is computed with it.
  CoverageOptions coverage;
  // Outlier, loss-scale, gross-reading and saturation thresholds.
  RobustOptions robust;
  // How the samples count (direction-balanced or plain time weighting) and the balance.
  Weighting weighting = Weighting::kDirectionBalanced;
  BalanceOptions balance;
  // How the prediction takes in the residual's structure.
  UncertaintyOptions uncertainty;
  // The nonlinearity guard's threshold and cost.
  StabilityOptions stability;
  // The field's inclination (dip) below the horizon where the device is used, degrees
  // in [-90, 90], e.g. from the World Magnetic Model: it turns the field-direction error
  // into compass heading error where the vertical of a sample is unknown. Unset: from
  // the accelerometer's static samples when there are any, else from the sweep of a
  // single-axis log, else kDefaultInclinationDeg (FitSummary::inclination_source).
  std::optional<double> inclination_deg;
  // The attitudes of use the verdict is taken over (--attitudes).
  AttitudesOfUse attitudes = AttitudesOfUse::kAuto;
  // Which accelerometer samples are static (their reading is the vertical).
  AccelerometerOptions accelerometer;
  // Fewest samples accepted. 10 = 9 parameters + 1.
  std::int64_t min_samples = 10;
  // Refine with Ceres. false returns the algebraic fit (for comparison and tests).
  bool refine = true;
  // Ceres iteration cap. Levenberg-Marquardt from the algebraic start converges in
  // under 20 iterations on every scenario in the test suites; 100 leaves a wide margin.
  int max_iterations = 100;
  // Threads evaluating the refinement's residuals (at least 1). Default: the hardware's
  // (std::thread::hardware_concurrency(), 1 when it is unknown); each thread takes
  // blocks of 1024 samples, so more threads than blocks gain nothing.
  int num_threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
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
