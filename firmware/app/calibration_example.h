/* Example calibration in the format `magcal_fit --format c-header` writes, used by the
 * default firmware build and the host tests. The numbers are illustrative (a board with a
 * 20-30 uT hard-iron offset and a few percent of soft iron), not a real board's fit: fit
 * your own from this firmware's raw output and pass it with
 *   cmake -DMAGCAL_FIRMWARE_CALIBRATION=/path/to/cal.h ...
 * Model: h = W (m - b); b in raw units (uT), subtracted; W row-major, symmetric. It has
 * no MAGCAL_CAL_ALIGNMENT, as headers written before it existed: the firmware then takes
 * R = I (calibration_data.c). */
#ifndef MAGCAL_CALIBRATION_DATA_H_
#define MAGCAL_CALIBRATION_DATA_H_

/* clang-format off */
#define MAGCAL_CAL_OFFSET {21.5f, -30.25f, 12.0f}
#define MAGCAL_CAL_SOFT_IRON {{1.02f, 0.015f, -0.01f}, {0.015f, 0.97f, 0.02f}, {-0.01f, 0.02f, 1.01f}}
/* clang-format on */
#define MAGCAL_CAL_FIELD_STRENGTH 48.5f

#endif /* MAGCAL_CALIBRATION_DATA_H_ */
