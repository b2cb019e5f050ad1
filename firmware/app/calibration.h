/* A magnetometer calibration applied on the device: h = W (m - b).
 *
 * The model is the library's (include/magcal/calibration.h): b is subtracted from the raw
 * sample m, then the symmetric soft-iron matrix W maps raw units to calibrated units.
 * Here the raw units are the firmware's uT output, so a calibration for the device must
 * be fitted from this firmware's own raw output (magcal_log, then magcal_fit --format
 * c-header). Floats only, no heap.
 */
#ifndef MAGCAL_FIRMWARE_CALIBRATION_H_
#define MAGCAL_FIRMWARE_CALIBRATION_H_

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
  float offset[3];       /* b: hard-iron offset, raw units (uT), subtracted */
  float soft_iron[3][3]; /* W: row-major, calibrated units per raw unit */
  float field_strength;  /* |h| expected after calibration, calibrated units */
} FirmwareCalibration;

/* The calibration compiled in from the header given by MAGCAL_FIRMWARE_CALIBRATION at
 * configure time, else firmware/app/calibration_example.h (calibration_data.c), whose
 * illustrative numbers only keep the code compiled and tested. */
extern const FirmwareCalibration kCompiledCalibration;

/* The calibration the device applies: &kCompiledCalibration when a header was given with
 * MAGCAL_FIRMWARE_CALIBRATION, else NULL, so that the example's numbers never reach a
 * real sensor and the `c` command answers "# no calibration compiled in". */
const FirmwareCalibration* calibration_compiled(void);

/* calibrated = W (raw - b). raw and calibrated may not alias. */
void calibration_apply(const FirmwareCalibration* calibration, const float raw[3],
                       float calibrated[3]);

#ifdef __cplusplus
}
#endif

#endif /* MAGCAL_FIRMWARE_CALIBRATION_H_ */
