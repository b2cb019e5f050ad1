// Direction-balanced sample weights (FitOptions::weighting): each region of the sphere of
// field directions counts about equally in the fit, however long the device stayed there.
//
// Why: the maximum-likelihood fit is efficient for white noise, but real logs carry model
// error (the field varies over the volume the device moves in, the sensor is not exactly
// an ellipsoid). With time weighting the fit then favours the directions where the device
// rested: on the BROAD trials, weighting by direction cuts the heading error the
// calibration adds by 10-40 % (docs/bound.md, "Direction balance").
//
// How: the calibrated directions are binned into equal-area cells (coverage_cell()). A
// cell holding more than `cap` times the median count of the occupied cells has its
// samples' weights lowered so that it counts as `cap` median cells (the median taken as
// at least min_median_count); every other sample
// keeps weight 1. On evenly covered data (any N) almost no cell exceeds the cap, so the
// fit stays the maximum-likelihood one and at the Cramer-Rao bound.
#ifndef MAGCAL_SRC_DIRECTION_BALANCE_H_
#define MAGCAL_SRC_DIRECTION_BALANCE_H_

#include <Eigen/Core>
#include "magcal/fit.h"

namespace magcal::internal {

// Weights (N, each in (0, 1]) for samples whose calibrated directions are the columns of
// `directions` (3 x N, any length; zero or non-finite columns get weight 1: they have no
// direction to balance). Precondition: options.Validate() is true.
Eigen::VectorXd direction_balance_weights(
    const Eigen::Ref<const Eigen::Matrix3Xd>& directions, const BalanceOptions& options);

}  // namespace magcal::internal

#endif  // MAGCAL_SRC_DIRECTION_BALANCE_H_
