#include "calibration.h"

void calibration_apply(const FirmwareCalibration* calibration, const float raw[3],
                       float calibrated[3]) {
  float centred[3];
  for (int i = 0; i < 3; ++i) centred[i] = raw[i] - calibration->offset[i];
  for (int row = 0; row < 3; ++row) {
    const float* w = calibration->soft_iron[row];
    calibrated[row] = w[0] * centred[0] + w[1] * centred[1] + w[2] * centred[2];
  }
}
