// The options of fit() (fit.h): the model and loss, the robust statistics, the
// weighting and its balance, the uncertainty's structure terms, the nonlinearity guard,
// the attitudes of use, the accelerometer and the gyroscope, gathered in FitOptions.
// Each default says why it is what it is; FitOptions::Validate checks them all.
#ifndef MAGCAL_FIT_OPTIONS_H_
#define MAGCAL_FIT_OPTIONS_H_

#include <algorithm>
#include <cstdint>
#include <optional>
#include <string>
#include <thread>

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
  // fit(const Samples&) uses a log's accelerometer (and its gyroscope for the static
  // test) when it has them. The gyroscope-aided fit is GyroscopeOptions::use.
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

// The gyroscope-aided fit (docs/gyroscope.md): between two samples about pair_seconds
// apart the calibrated field turns by the rotation the gyroscope measured, which holds
// whatever the field's strength at the two places. fit(const Samples&) adds these
// equations to the magnitude's, with the gyroscope's bias and its timing against the
// magnetometer estimated, on a log with a gyroscope in known units and a time column.
struct GyroscopeOptions {
  // fit(const Samples&) uses a log's gyroscope when it has one (and a time column).
  bool use = true;
  // Seconds between the two samples of a pair. 1: long enough for the device to turn by
  // tens of degrees at a hand's pace, short enough that the gyroscope's noise and its
  // bias's error integrate to a small angle and the device has moved little through a
  // field that varies with position (0.5-2.8 s: 0.75-0.84 deg on BROAD trial 02, 1.21-1.60
  // on trial 21, mean of 5 draws; 1 s: 0.75 and 1.36).
  double pair_seconds = 1.0;
  // Largest timing offset between the magnetometer and the gyroscope believed, seconds.
  // 0.1: ten sample periods at 100 Hz, beyond any sensor's filter and read latency; a
  // larger one is a log whose columns do not belong together.
  double max_delay_s = 0.1;
  // The gyroscope-aided calibration is used only when it turns the calibrated field
  // direction (RMS over the sphere) by at most this many of the magnitude-only fit's
  // predicted direction errors. 3: the two fits share the magnitude and its structured
  // residual, so their difference is within the magnitude-only uncertainty when the
  // gyroscope agrees with the magnetometer; gyroscope axes that are not the
  // magnetometer's, a wrong unit or a wrong time column move it by far more.
  double max_shift_ratio = 3.0;

  // True when pair_seconds and max_delay_s are positive and finite and max_shift_ratio
  // is positive.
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
  // The gyroscope-aided fit.
  GyroscopeOptions gyroscope;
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

}  // namespace magcal

#endif  // MAGCAL_FIT_OPTIONS_H_
