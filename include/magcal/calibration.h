// magcal: the calibration model, stated once.
//
//   h = R W (m - b)
//
//   m  raw magnetometer sample, 3-vector, in the input's units (uT, gauss, counts...).
//   b  hard-iron offset, 3-vector, in the same units as m. It is SUBTRACTED from the raw
//      sample. (ArduPilot's COMPASS_OFS is added instead: its offset is -b.)
//   W  soft-iron matrix, 3x3, symmetric positive definite. It maps raw units to
//      calibrated units.
//   R  alignment: the rotation from the magnetometer's frame to the accelerometer's
//      (orthonormal, det +1). Only a fit that also sees gravity can estimate it (the dip
//      between gravity and the field is fixed at one place); otherwise it is absent and
//      R = I: h stays in the magnetometer's own frame.
//   h  calibrated field. When the sensor turns in a uniform field, |h| is constant and
//      equals field_strength (R does not change |h|).
//
// Why W is symmetric: the fit sees only |h|, and |R W (m - b)| = |W (m - b)| for every
// rotation R. Any general matrix A factors as A = R W (polar decomposition) with W =
// sqrt(A^T A) symmetric positive definite, so the rotation part R is not observable from
// magnitude alone. We fix it to the identity: W is then the unique correction that does
// not rotate the sensor frame. The accelerometer makes R observable: the fit that uses it
// estimates R separately (Calibration::alignment) and W stays symmetric.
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
#include <optional>
#include <string>

namespace magcal {

// Where a calibration's dip angle comes from.
enum class DipSource {
  kEstimated,  // fitted from the data (magnetometer with accelerometer)
  kGiven,      // given by the user (e.g. from the World Magnetic Model)
};

// The dip (inclination) of the local field: the angle from the horizontal plane down to
// the field, in degrees, -90 to 90; positive where the field points below the horizon
// (the northern hemisphere), as the World Magnetic Model's I. The angle between the
// calibrated field and gravity (down) is 90 - degrees.
struct Dip {
  double degrees = 0.0;
  DipSource source = DipSource::kEstimated;
};

inline const char* to_string(DipSource source) {
  return source == DipSource::kGiven ? "given" : "estimated";
}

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
  // R: rotation from the magnetometer's frame to the accelerometer's, when a fit
  // estimated it; absent means R = I (h in the magnetometer's frame). Validate() checks
  // that it is a rotation (orthonormal, det +1, to kAlignmentTolerance).
  std::optional<Eigen::Matrix3d> alignment;
  // The local field's dip, when a fit estimated it or the user gave it. Not used by
  // apply(): it describes the field, for a consumer that checks it.
  std::optional<Dip> dip;

  // R, the identity when alignment is absent.
  Eigen::Matrix3d rotation() const {
    return alignment ? *alignment : Eigen::Matrix3d::Identity().eval();
  }

  // h = R W (m - b) for one raw sample m (R applied last: exactly R times the h of the
  // same calibration without alignment).
  Eigen::Vector3d apply(const Eigen::Vector3d& raw) const {
    const Eigen::Vector3d h = soft_iron * (raw - offset);
    return alignment ? (*alignment * h).eval() : h;
  }

  // h = R W (m - b) for each column of a 3xN batch of raw samples.
  Eigen::Matrix3Xd apply_batch(const Eigen::Ref<const Eigen::Matrix3Xd>& raw) const {
    Eigen::Matrix3Xd h = soft_iron * (raw.colwise() - offset);
    if (alignment) h = *alignment * h;
    return h;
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
  // Largest |(R^T R - I)_ij| accepted for the alignment. A rotation
  // written with 6 decimals stays within it; |R x| then differs from |x| by at most
  // about 1e-5 relative (a heading change below 0.001 deg).
  static constexpr double kAlignmentTolerance = 1e-5;

  // True when every number is finite and within the bounds above, W is symmetric (to
  // 1e-9 relative) and positive definite, field_strength > 0, the alignment (when
  // present) is a rotation and the dip (when present) is within -90 to 90 degrees.
  // Otherwise false, with the reason, naming the field, in *error.
  bool Validate(std::string* error) const {
    auto fail = [error](const std::string& why) { return Refuse(error, why); };
    auto bound = [](double value) { return Number(value, 6); };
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
    return ValidateAlignmentAndDip(error);
  }

  // The part of Validate() for alignment and dip.
  bool ValidateAlignmentAndDip(std::string* error) const {
    auto fail = [error](const std::string& why) { return Refuse(error, why); };
    auto number = [](double value) { return Number(value, 3); };
    if (alignment) {
      const Eigen::Matrix3d& r = *alignment;
      if (!r.allFinite()) return fail("alignment has a non-finite value");
      const double off =
          (r.transpose() * r - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
      if (!(off <= kAlignmentTolerance)) {
        return fail("alignment is not a rotation: R^T R differs from the identity by " +
                    number(off) + " (at most " + number(kAlignmentTolerance) + ")");
      }
      // Orthonormal, so det R is +-1 (to the tolerance): -1 is a reflection.
      const double det = r.determinant();
      if (!(det > 0.0)) {
        return fail("alignment is not a rotation: its determinant is " + number(det) +
                    " (a reflection: an axis is flipped), a rotation's is +1");
      }
    }
    if (dip) {
      if (!(std::fabs(dip->degrees) <= 90.0)) {
        return fail("dip must be a finite angle between -90 and 90 degrees");
      }
      if (dip->source != DipSource::kEstimated && dip->source != DipSource::kGiven) {
        return fail("dip has an unknown source");
      }
    }
    return true;
  }

 private:
  // Validate()'s refusal: the reason into *error (when given), false.
  static bool Refuse(std::string* error, const std::string& why) {
    if (error != nullptr) *error = why;
    return false;
  }
  // `value` printed with %g to `digits` significant digits.
  static std::string Number(double value, int digits) {
    char text[32];
    std::snprintf(text, sizeof(text), "%.*g", digits, value);
    return std::string(text);
  }
};

}  // namespace magcal

#endif  // MAGCAL_CALIBRATION_H_
