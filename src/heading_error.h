// The predicted heading error of a fit: from the covariance of its parameters (white
// noise and structure, residual_structure.h), mapped to compass heading over three sets
// of attitudes (docs/bound.md, "Predicted heading error"):
//  - the attitudes of use, which decide the verdict: every heading at the tilts the log
//    visited when each sample's vertical is known (an accelerometer); the sweep itself
//    for a single-axis sweep (its axis is the vertical); otherwise every attitude, since
//    the log does not say how the device will be held;
//  - the field directions the log visited;
//  - the whole sphere.
//
// Heading. A direction error e (rad, perpendicular to the calibrated direction u) turns
// the compass by k.e / cos(dip), with k the horizontal unit vector perpendicular to the
// field's horizontal part and cos(dip) = |P_up u|. When the vertical is unknown its
// rotation about u is averaged over: E[heading^2] = |e|^2 / (2 cos^2 inclination).
#ifndef MAGCAL_SRC_HEADING_ERROR_H_
#define MAGCAL_SRC_HEADING_ERROR_H_

#include <Eigen/Core>
#include <optional>

#include "ellipsoid.h"

namespace magcal::internal {

// Where the verdict's attitudes of use come from.
enum class UseEnvelope {
  kVertical,   // each sample's vertical is known: every heading at the visited tilts
  kSweepAxis,  // a single-axis sweep: the sweep, its axis taken as the vertical
  kSphere,     // unknown: every attitude
};

// What the heading mapping needs to know about the log besides the fit: each sample's
// vertical, a single-axis sweep's axis, the inclination.
struct HeadingContext {
  // Each sample's vertical (unit, sensor frame; zero where unknown), or null.
  const Eigen::Matrix3Xd* verticals = nullptr;
  // The sweep axis of a single-axis log (unit), when there is one and no verticals.
  std::optional<Eigen::Vector3d> sweep_axis;
  // The field's inclination below the horizon, radians, for the figures that average
  // over an unknown vertical.
  double inclination_rad = 0.0;
};

struct HeadingErrorInputs {
  Ellipsoid ellipsoid;
  // Covariance of theta (ellipsoid.h), raw units squared: white noise and structure
  // (residual_structure.h).
  Matrix9d covariance = Matrix9d::Zero();
  // Calibrated directions of the samples (3 x N); columns that are zero are skipped.
  const Eigen::Matrix3Xd* directions = nullptr;
  HeadingContext context;
};

struct HeadingErrorPrediction {
  UseEnvelope envelope = UseEnvelope::kSphere;
  double use_deg = 0.0;      // over the attitudes of use
  double visited_deg = 0.0;  // over the visited field directions
  double sphere_deg = 0.0;   // over the whole sphere
};

// Each figure is linear in the covariance: its square (rad^2) is trace(Q Sigma) for a
// 9 x 9 form Q that depends only on the fit's ellipsoid, its directions and the context.
// The forms are built once per fit and serve every covariance (white noise, with
// structure), and the form of the 3-D direction error over the sphere
// (direction_error_quadratic_form(), uncertainty.h) comes with them.
struct HeadingErrorForms {
  UseEnvelope envelope = UseEnvelope::kSphere;
  Matrix9d use = Matrix9d::Zero();
  Matrix9d visited = Matrix9d::Zero();
  Matrix9d sphere = Matrix9d::Zero();
  Matrix9d direction = Matrix9d::Zero();
};

// Precondition: directions has the samples' calibrated directions (zero columns are
// skipped); context.verticals, when given, has as many columns.
HeadingErrorForms heading_error_forms(const Ellipsoid& ellipsoid,
                                      const Eigen::Matrix3Xd& directions,
                                      const HeadingContext& context);

HeadingErrorPrediction predict_heading_error(const HeadingErrorForms& forms,
                                             const Matrix9d& covariance);

// heading_error_forms() then the prediction for inputs.covariance. Precondition:
// inputs.directions is non-null; verticals, when given, has as many columns.
HeadingErrorPrediction predict_heading_error(const HeadingErrorInputs& inputs);

// sqrt(max(0, trace(form covariance))) in degrees: a figure from its form.
double figure_deg(const Matrix9d& form, const Matrix9d& covariance);

// Covariance (3 x 3, rad^2, calibrated frame) of the calibrated direction at unit
// direction u for a theta covariance: G Sigma G' with G = -P_u M^-1 [I | S(u)]
// (docs/bound.md).
Eigen::Matrix3d direction_error_covariance(const Eigen::Matrix3d& shape_inverse,
                                           const Matrix9d& covariance,
                                           const Eigen::Vector3d& u);

// Heading-error variance (rad^2) at calibrated direction u with vertical `up` (unit), for
// direction-error covariance `c` (rad^2); 0 when u is vertical (no heading there).
double heading_variance(const Eigen::Vector3d& u, const Eigen::Vector3d& up,
                        const Eigen::Matrix3d& c);

}  // namespace magcal::internal

#endif  // MAGCAL_SRC_HEADING_ERROR_H_
