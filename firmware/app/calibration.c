#include "calibration.h"

void calibration_apply(const FirmwareCalibration* calibration, const float raw[3],
                       float calibrated[3]) {
  float centred[3], scaled[3];
  for (int i = 0; i < 3; ++i) centred[i] = raw[i] - calibration->offset[i];
  float* out = calibration->aligned ? scaled : calibrated;
  for (int row = 0; row < 3; ++row) {
    const float* w = calibration->soft_iron[row];
    out[row] = w[0] * centred[0] + w[1] * centred[1] + w[2] * centred[2];
  }
  if (!calibration->aligned) return;
  /* R last, as the library: exactly R times the result without it. */
  for (int row = 0; row < 3; ++row) {
    const float* r = calibration->alignment[row];
    calibrated[row] = r[0] * scaled[0] + r[1] * scaled[1] + r[2] * scaled[2];
  }
}
