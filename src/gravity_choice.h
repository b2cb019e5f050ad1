// The accelerometer-aided model choice of fit(const Samples&) (issue 13; docs/gravity.md,
// "In fit()"): after the magnitude-only pipeline, on a log with an accelerometer,
//  1. the start: the magnitude-only calibration when it produced one (kOk, or refused on
//     its quality figures), else the algebraic start (symmetric, else sphere), as for a
//     level-only log that the magnitude-only fit refuses;
//  2. the weights: the direction balance of the start's directions (or 1 with
//     Weighting::kTime), 0 for the outliers and the saturated samples the magnitude-only
//     fit left out;
//  3. fit_with_gravity() (gravity_fit.h) with the accelerometer in m/s^2 (converted from
//     g or mg; in any other unit scaled so that its median |a| is g), the gyroscope in
//     rad/s (left out when its unit is unknown), FitOptions::inclination_deg as the known
//     inclination;
//  4. the choice: the joint fit when it is kOk (its dip residual consistent with its
//     noise) and either the magnitude-only fit refused, or the joint prediction is no
//     larger than the magnitude-only one, or the misalignment it finds is significant
//     (beyond kSignificantMisalignmentSigmas: a rotation the magnitude cannot see). The
//     joint prediction is its white-noise figure with the time-block sandwich of its
//     residuals (structure correlated in time) and the magnitude-only fit's structured
//     part (predicted less noise alone, when that fit has figures) in quadrature, over
//     the static samples' attitudes; the verdict (acceptance.h) then judges it.
//     Otherwise the magnitude-only summary is kept, FitSummary::gravity says why, and a
//     refusal's message ends with the joint fit's reason.
#ifndef MAGCAL_SRC_GRAVITY_CHOICE_H_
#define MAGCAL_SRC_GRAVITY_CHOICE_H_

#include <Eigen/Core>
#include <string>

#include "heading_setup.h"
#include "magcal/fit.h"

namespace magcal::internal {

// A misalignment counts as significant beyond this many of its RMS standard deviations
// (sqrt(tr Cov(r))). 3: about 3 % of fits of an aligned sensor pass it by chance (the
// chi distribution with 3 degrees of freedom at 3 x sqrt(3) / sqrt(3)).
inline constexpr double kSignificantMisalignmentSigmas = 3.0;

// The accelerometer's readings in m/s^2 from `units` (Samples::accel_units): "m/s^2"
// as they are, "g" and "mg" converted, any other unit scaled so that the median |a| of
// the finite readings is standard gravity (a log's accelerometer is near rest most of
// the time). NaN columns stay NaN.
Eigen::Matrix3Xd accel_in_mps2(const Eigen::Matrix3Xd& accel, const std::string& units);

// Steps 1-4 above. `magnitude_only` is fit()'s summary of raw (3 x N) without the joint
// fit; inertial.accel must be non-null with N columns (the gyroscope optional).
FitSummary choose_with_gravity(const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
                               const InertialSamples& inertial,
                               const std::string& accel_units, const FitOptions& options,
                               FitSummary magnitude_only);

}  // namespace magcal::internal

#endif  // MAGCAL_SRC_GRAVITY_CHOICE_H_
