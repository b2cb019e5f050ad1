// magcal: the calibration model, stated once.
//
//   h = W (m - b)
//
//   m  raw magnetometer sample, 3-vector, in the input's units (uT, gauss, counts...).
//   b  hard-iron offset, 3-vector, in the same units as m. It is SUBTRACTED from the raw
//      sample. (ArduPilot's COMPASS_OFS is added instead: its offset is -b.)
//   W  soft-iron matrix, 3x3, symmetric positive definite. It maps raw units to
//      calibrated units.
//   h  calibrated field. When the sensor turns in a uniform field, |h| is constant and
//      equals field_strength.
//
// Why W is symmetric: the fit sees only |h|, and |R W (m - b)| = |W (m - b)| for every
// rotation R. Any general matrix A factors as A = R W (polar decomposition) with W =
// sqrt(A^T A) symmetric positive definite, so the rotation part R is not observable from
// magnitude alone. We fix it to the identity: W is then the unique correction that does
// not rotate the sensor frame.
//
// Scale: when the field strength is given (magcal_fit --field F), W maps raw units to the
// units of F and field_strength = F. Otherwise W is normalised to det(W) = 1, so
// calibrated samples stay in the input's units, and field_strength is the fitted radius
// (the geometric mean of the ellipsoid's semi-axes).
//
// The raw sample lives in the sensor frame of the magnetometer itself. For an MPU-9250
// the AK8963's axes differ from the accelerometer's (see docs/model.md); magcal does not
// reorder axes.
//
// This header needs Eigen only: AHRS code that applies a calibration includes it alone.
#ifndef MAGCAL_CALIBRATION_H_
#define MAGCAL_CALIBRATION_H_

#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstdio>
#include <string>

namespace magcal {

struct Calibration {
  // b: hard-iron offset, in the input's units. Subtracted from the raw sample.
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();
  // W: symmetric positive-definite soft-iron matrix, calibrated units per raw unit.
  Eigen::Matrix3d soft_iron = Eigen::Matrix3d::Identity();
  // |h|: local field strength in calibrated units (given, or the fitted radius).
  double field_strength = 1.0;
  // Units of the raw input, e.g. "uT", "gauss", "counts"; empty when unknown.
  std::string raw_units;
  // Units of the calibrated output: those of --field when given, else raw_units.
  std::string field_units;

  // h = W (m - b) for one raw sample m.
  Eigen::Vector3d apply(const Eigen::Vector3d& raw) const {
    return soft_iron * (raw - offset);
  }

  // h = W (m - b) for each column of a 3xN batch of raw samples.
  Eigen::Matrix3Xd apply_batch(const Eigen::Ref<const Eigen::Matrix3Xd>& raw) const {
    return soft_iron * (raw.colwise() - offset);
  }

  // M = F W^-1, raw units: the raw samples lie on the ellipsoid m = b + M u, |u| = 1
  // (what a figure draws, a simulator samples and a view shows). The one place this is
  // written. Not symmetrised: symmetric to round-off when W is. Needs W invertible
  // (Validate()).
  Eigen::Matrix3d ellipsoid_shape() const { return field_strength * soft_iron.inverse(); }

  // Magnitude bounds checked by Validate(). fit() accepts typical sample magnitudes and
  // field strengths of 1e-20 to 1e20 (FitOptions::field_strength), so a fitted offset and
  // field strength stay near that range and W = field / radius within 1e-40 to 1e40. One
  // decade of margin on each side covers a fitted radius a little off the typical
  // magnitude. Within these bounds W (m - b) for |m| <= kMaxOffset stays below 1e63,
  // finite in double (and |h|^2 too): a hand-edited 1e200 cannot turn into inf.
  static constexpr double kMaxOffset = 1e21;          // |b_i|, raw units
  static constexpr double kMinFieldStrength = 1e-21;  // calibrated units
  static constexpr double kMaxFieldStrength = 1e21;   // calibrated units
  static constexpr double kMinSoftIronScale = 1e-41;  // largest |W_ij|, lower bound
  static constexpr double kMaxSoftIronScale = 1e41;   // largest |W_ij|, upper bound

  // True when every number is finite and within the bounds above, W is symmetric (to
  // 1e-9 relative) and positive definite, and field_strength > 0. Otherwise false, with
  // the reason in *error.
  bool Validate(std::string* error) const {
    auto fail = [error](const std::string& why) {
      if (error != nullptr) *error = why;
      return false;
    };
    auto bound = [](double value) {
      char text[16];
      std::snprintf(text, sizeof(text), "%g", value);
      return std::string(text);
    };
    if (!offset.allFinite()) return fail("offset has a non-finite value");
    if (!soft_iron.allFinite()) return fail("soft_iron has a non-finite value");
    if (!std::isfinite(field_strength) || field_strength <= 0.0) {
      return fail("field_strength must be a positive finite number");
    }
    if (!(offset.cwiseAbs().maxCoeff() <= kMaxOffset)) {
      return fail("offset has a value beyond +-" + bound(kMaxOffset) +
                  " (no magnetometer reads that in any unit)");
    }
    if (!(field_strength >= kMinFieldStrength && field_strength <= kMaxFieldStrength)) {
      return fail("field_strength must be between " + bound(kMinFieldStrength) + " and " +
                  bound(kMaxFieldStrength));
    }
    const double scale = soft_iron.cwiseAbs().maxCoeff();
    if (!(scale > 0.0)) return fail("soft_iron is zero");
    if (!(scale >= kMinSoftIronScale && scale <= kMaxSoftIronScale)) {
      return fail("soft_iron's largest entry must be between " +
                  bound(kMinSoftIronScale) + " and " + bound(kMaxSoftIronScale) +
                  " in magnitude");
    }
    if ((soft_iron - soft_iron.transpose()).cwiseAbs().maxCoeff() > 1e-9 * scale) {
      return fail("soft_iron is not symmetric");
    }
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(soft_iron,
                                                               Eigen::EigenvaluesOnly);
    if (!(eigen.eigenvalues().minCoeff() > 1e-12 * scale)) {
      return fail("soft_iron is not positive definite");
    }
    return true;
  }
};

}  // namespace magcal

#endif  // MAGCAL_CALIBRATION_H_
