/* A magnetometer calibration applied on the device: h = R W (m - b).
 *
 * The model is the library's (include/magcal/calibration.h): b is subtracted from the raw
 * sample m, then the symmetric soft-iron matrix W maps raw units to calibrated units,
 * then the alignment R (when `aligned`) rotates the result from the magnetometer's frame
 * to the accelerometer's. Only a host fit that used the accelerometer estimates R, so
 * only a compiled-in header (MAGCAL_CAL_ALIGNMENT) brings one; the on-device fit leaves
 * aligned = 0 (R = I), and a zero-initialised calibration has no alignment.
 * Here the raw units are the firmware's uT output, so a calibration for the device must
 * be fitted from this firmware's own raw output (magcal_log, then magcal_fit --format
 * c-header). Floats only, no heap.
 */
#ifndef MAGCAL_FIRMWARE_CALIBRATION_H_
#define MAGCAL_FIRMWARE_CALIBRATION_H_

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
  float offset[3];       /* b: hard-iron offset, raw units (uT), subtracted */
  float soft_iron[3][3]; /* W: row-major, calibrated units per raw unit */
  float field_strength;  /* |h| expected after calibration, calibrated units */
  uint32_t aligned;      /* 1: apply alignment after W; 0: R = I, alignment unused */
  float alignment[3][3]; /* R: row-major, magnetometer frame to accelerometer frame */
} FirmwareCalibration;

/* The calibration compiled in from the header given by MAGCAL_FIRMWARE_CALIBRATION at
 * configure time, else firmware/app/calibration_example.h (calibration_data.c), whose
 * illustrative numbers only keep the code compiled and tested. */
extern const FirmwareCalibration kCompiledCalibration;

/* The calibration the device applies: &kCompiledCalibration when a header was given with
 * MAGCAL_FIRMWARE_CALIBRATION, else NULL, so that the example's numbers never reach a
 * real sensor and the `c` command answers "# no calibration compiled in". */
const FirmwareCalibration* calibration_compiled(void);

/* calibrated = R (W (raw - b)), R = I unless aligned. raw and calibrated may not alias.
 */
void calibration_apply(const FirmwareCalibration* calibration, const float raw[3],
                       float calibrated[3]);

#ifdef __cplusplus
}
#endif

#endif /* MAGCAL_FIRMWARE_CALIBRATION_H_ */
