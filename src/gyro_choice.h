// The gyroscope-aided choice of fit(const Samples&) (docs/gyroscope.md, "In fit()"),
// after the magnitude-only pipeline and the accelerometer-aided choice, on a log with a
// gyroscope in known units and a time column, unless GyroscopeOptions::use is false:
//  1. it runs only on an accepted magnitude-only calibration that the accelerometer-aided
//     fit did not replace (a refused one stays refused: the figures below are never
//     below the magnitude-only ones);
//  2. fit_with_gyro() (gyro_fit.h) from that calibration, with its weights
//  (aided_start.h);
//  3. the check: the RMS angle over the sphere between the field directions of the two
//     calibrations (FitSummary::Gyroscope::shift_deg) must be at most max_shift_ratio
//     times the magnitude-only predicted_direction_error_deg. The two fits share the
//     magnitude rows, so they differ by less than the magnitude-only uncertainty when
//     the gyroscope agrees with the magnetometer; axes that are not the magnetometer's,
//     a wrong unit or time column move the fit by far more;
//  4. the summary: the gyroscope-aided calibration (offset and W; the field strength
//     convention of the magnitude-only one), and every predicted figure the larger of
//     the magnitude-only figure and the gyroscope-aided fit's own (its time-block
//     sandwich over the whole sphere; the larger, not the two in quadrature: that
//     sandwich holds the magnitude rows' time structure, which the magnitude-only figure
//     holds already). The gyroscope reduces the error a varying field puts into the
//     magnitude (on the BROAD trials by 30-35 %), but no figure of the log says by how
//     much, so the prediction keeps the magnitude-only figure: it overstates the error
//     rather than understate it (docs/gyroscope.md). The covariance stays the
//     magnitude-only one, for the same reason.
// Otherwise the summary is returned unchanged with FitSummary::gyroscope saying why.
#ifndef MAGCAL_SRC_GYRO_CHOICE_H_
#define MAGCAL_SRC_GYRO_CHOICE_H_

#include <Eigen/Core>
#include <vector>

#include "magcal/fit.h"

namespace magcal::internal {

// Steps 1-4 above. gyro is 3 x N in rad/s (NaN where missing), time_s N entries.
FitSummary choose_with_gyro(const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
                            const Eigen::Ref<const Eigen::Matrix3Xd>& gyro,
                            const std::vector<double>& time_s, const FitOptions& options,
                            FitSummary summary);

}  // namespace magcal::internal

#endif  // MAGCAL_SRC_GYRO_CHOICE_H_
