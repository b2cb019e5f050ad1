/* Compiles in the calibration header: MAGCAL_FIRMWARE_CALIBRATION_HEADER names a file
 * written by `magcal_fit --format c-header` (set by the CMake option
 * MAGCAL_FIRMWARE_CALIBRATION), else the committed example, which keeps
 * kCompiledCalibration compiled and tested but is never applied: calibration_compiled()
 * is then NULL. */
#include <stddef.h>

#include "calibration.h"

#ifdef MAGCAL_FIRMWARE_CALIBRATION_HEADER
#include MAGCAL_FIRMWARE_CALIBRATION_HEADER
#else
#include "calibration_example.h"
#endif

#if !defined(MAGCAL_CAL_OFFSET) || !defined(MAGCAL_CAL_SOFT_IRON) || \
    !defined(MAGCAL_CAL_FIELD_STRENGTH)
#error \
    "calibration header must define MAGCAL_CAL_OFFSET, MAGCAL_CAL_SOFT_IRON and MAGCAL_CAL_FIELD_STRENGTH"
#endif

/* MAGCAL_CAL_ALIGNMENT (R) is in every header magcal_fit writes now, the identity when no
 * alignment was estimated; a header written before it existed has none: R = I. */
#ifdef MAGCAL_CAL_ALIGNMENT
#define CALIBRATION_ALIGNED 1u
#define CALIBRATION_ALIGNMENT MAGCAL_CAL_ALIGNMENT
#else
#define CALIBRATION_ALIGNED 0u
#define CALIBRATION_ALIGNMENT                                    \
  {                                                              \
    {1.0f, 0.0f, 0.0f}, {0.0f, 1.0f, 0.0f}, { 0.0f, 0.0f, 1.0f } \
  }
#endif

const FirmwareCalibration kCompiledCalibration = {
    MAGCAL_CAL_OFFSET,   MAGCAL_CAL_SOFT_IRON,  MAGCAL_CAL_FIELD_STRENGTH,
    CALIBRATION_ALIGNED, CALIBRATION_ALIGNMENT,
};

const FirmwareCalibration* calibration_compiled(void) {
#ifdef MAGCAL_FIRMWARE_CALIBRATION_HEADER
  return &kCompiledCalibration;
#else
  return NULL; /* the example is not a calibration of this device */
#endif
}
