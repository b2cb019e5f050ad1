#include "calstore.h"

#include <math.h>
#include <stddef.h>
#include <string.h>

const CalstoreLayout kDefaultCalstoreLayout = {{28u, 29u}, {0x00070000u, 0x00078000u}};

/* Bytes the CRC covers: everything before the CRC word. */
#define RECORD_LENGTH ((uint16_t)offsetof(CalstoreRecord, crc))

uint32_t calstore_crc32(const void* data, uint32_t bytes) {
  const uint8_t* p = (const uint8_t*)data;
  uint32_t crc = 0xFFFFFFFFu;
  for (uint32_t i = 0; i < bytes; ++i) {
    crc ^= p[i];
    for (int bit = 0; bit < 8; ++bit)
      crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
  }
  return crc ^ 0xFFFFFFFFu;
}

/* R^T R = I to 1e-4 per entry, det R > 0. */
static int alignment_is_rotation(const float (*r)[3]) {
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      if (!(fabsf(r[i][j]) <= 1.0001f)) return 0; /* also refuses NaN */
      const float dot = r[0][i] * r[0][j] + r[1][i] * r[1][j] + r[2][i] * r[2][j];
      if (!(fabsf(dot - (i == j ? 1.0f : 0.0f)) <= 1e-4f)) return 0;
    }
  }
  const float det = r[0][0] * (r[1][1] * r[2][2] - r[1][2] * r[2][1]) -
                    r[0][1] * (r[1][0] * r[2][2] - r[1][2] * r[2][0]) +
                    r[0][2] * (r[1][0] * r[2][1] - r[1][1] * r[2][0]);
  return det > 0.0f;
}

int calstore_calibration_valid(const FirmwareCalibration* c) {
  const float(*w)[3] = c->soft_iron;
  float largest = 0.0f;
  for (int i = 0; i < 3; ++i) {
    if (!(fabsf(c->offset[i]) < INFINITY)) return 0;
    for (int j = 0; j < 3; ++j) {
      if (!(fabsf(w[i][j]) < INFINITY)) return 0;
      if (fabsf(w[i][j]) > largest) largest = fabsf(w[i][j]);
    }
  }
  if (!(c->field_strength > 0.0f) || !(c->field_strength < INFINITY)) return 0;
  if (c->aligned > 1u || (c->aligned == 1u && !alignment_is_rotation(c->alignment))) {
    return 0;
  }
  /* Symmetric to float rounding of the fit's symmetrisation. */
  for (int i = 0; i < 3; ++i) {
    for (int j = i + 1; j < 3; ++j) {
      if (fabsf(w[i][j] - w[j][i]) > 1e-6f * largest) return 0;
    }
  }
  /* Positive definite: the leading principal minors are positive (Sylvester). */
  const float minor2 = w[0][0] * w[1][1] - w[0][1] * w[1][0];
  const float det = w[0][0] * (w[1][1] * w[2][2] - w[1][2] * w[2][1]) -
                    w[0][1] * (w[1][0] * w[2][2] - w[1][2] * w[2][0]) +
                    w[0][2] * (w[1][0] * w[2][1] - w[1][1] * w[2][0]);
  return w[0][0] > 0.0f && minor2 > 0.0f && det > 0.0f;
}

/* A version 1 record (its bytes at `bytes`) as a version 2 one with aligned = 0 and the
 * alignment zero, as the on-device fit leaves it; the CRC checked over its own 76 bytes
 * (TORN when it fails). */
static CalstoreStatus read_version_1(const uint8_t* bytes, CalstoreRecord* record) {
  uint32_t crc;
  memcpy(&crc, bytes + CALSTORE_VERSION_1_LENGTH, sizeof crc);
  if (calstore_crc32(bytes, CALSTORE_VERSION_1_LENGTH) != crc) return CALSTORE_TORN;
  const size_t common = offsetof(CalstoreRecord, calibration.aligned); /* 64 */
  memset(record, 0, sizeof *record);
  memcpy(record, bytes, common);
  memcpy(&record->predicted_heading_error_deg, bytes + common, 4);
  memcpy(&record->coverage, bytes + common + 4, 4);
  memcpy(&record->samples, bytes + common + 8, 4);
  record->crc = crc;
  if (!calstore_calibration_valid(&record->calibration)) return CALSTORE_INVALID;
  return CALSTORE_OK;
}

/* What one sector holds. */
static CalstoreStatus read_slot(const CalstoreFlash* flash, uint32_t address,
                                CalstoreRecord* record) {
  const uint8_t* bytes = flash->read(flash->context, address);
  memcpy(record, bytes, sizeof *record);
  if (record->magic == CALSTORE_MAGIC && record->version == CALSTORE_VERSION_1 &&
      record->length == CALSTORE_VERSION_1_LENGTH) {
    return read_version_1(bytes, record);
  }
  if (record->magic != CALSTORE_MAGIC) {
    /* Blank (erased flash reads 0xFF) or a cut that left the magic unwritten. */
    const uint8_t* copied = (const uint8_t*)record;
    for (size_t i = 0; i < sizeof *record; ++i) {
      if (copied[i] != 0xFFu) return CALSTORE_TORN;
    }
    return CALSTORE_EMPTY;
  }
  if (record->length != RECORD_LENGTH ||
      calstore_crc32(record, RECORD_LENGTH) != record->crc) {
    /* A version with another length has its own CRC span: check the version first. */
    if (record->version != CALSTORE_VERSION) return CALSTORE_OLD_VERSION;
    return CALSTORE_TORN;
  }
  if (record->version != CALSTORE_VERSION) return CALSTORE_OLD_VERSION;
  if (!calstore_calibration_valid(&record->calibration)) return CALSTORE_INVALID;
  return CALSTORE_OK;
}

/* Index (0, 1) of the newest valid record, or -1; the statuses of both slots. */
static int newest(const CalstoreFlash* flash, const CalstoreLayout* layout,
                  CalstoreRecord records[2], CalstoreStatus statuses[2]) {
  for (int slot = 0; slot < 2; ++slot) {
    statuses[slot] = read_slot(flash, layout->address[slot], &records[slot]);
  }
  if (statuses[0] == CALSTORE_OK && statuses[1] == CALSTORE_OK) {
    /* Sequence numbers compared by signed difference: wrap-around safe. */
    return (int32_t)(records[1].sequence - records[0].sequence) > 0 ? 1 : 0;
  }
  if (statuses[0] == CALSTORE_OK) return 0;
  if (statuses[1] == CALSTORE_OK) return 1;
  return -1;
}

CalstoreStatus calstore_load(const CalstoreFlash* flash, const CalstoreLayout* layout,
                             CalstoreRecord* record) {
  CalstoreRecord records[2];
  CalstoreStatus statuses[2];
  const int slot = newest(flash, layout, records, statuses);
  if (slot >= 0) {
    *record = records[slot];
    return CALSTORE_OK;
  }
  /* Report the most telling of the two failures: anything but blank. */
  for (int s = 0; s < 2; ++s) {
    if (statuses[s] != CALSTORE_EMPTY) return statuses[s];
  }
  return CALSTORE_EMPTY;
}

CalstoreStatus calstore_save(const CalstoreFlash* flash, const CalstoreLayout* layout,
                             const FirmwareCalibration* calibration,
                             float predicted_heading_error_deg, float coverage,
                             uint32_t samples, int* flash_status) {
  if (!calstore_calibration_valid(calibration)) return CALSTORE_INVALID;
  CalstoreRecord records[2];
  CalstoreStatus statuses[2];
  const int current = newest(flash, layout, records, statuses);
  const int target = current == 0 ? 1 : 0;
  /* The page as the IAP wants it: word aligned in RAM, 256 bytes, 0xFF after the record.
   */
  uint32_t page[CALSTORE_PAGE_BYTES / 4];
  memset(page, 0xFF, sizeof page);
  CalstoreRecord record;
  memset(&record, 0, sizeof record);
  record.magic = CALSTORE_MAGIC;
  record.version = CALSTORE_VERSION;
  record.length = RECORD_LENGTH;
  record.sequence = current >= 0 ? records[current].sequence + 1u : 1u;
  record.calibration = *calibration;
  record.predicted_heading_error_deg = predicted_heading_error_deg;
  record.coverage = coverage;
  record.samples = samples;
  record.crc = calstore_crc32(&record, RECORD_LENGTH);
  memcpy(page, &record, sizeof record);

  int status = flash->erase(flash->context, layout->sector[target]);
  if (status == 0) {
    status = flash->program(flash->context, layout->sector[target],
                            layout->address[target], page, CALSTORE_PAGE_BYTES);
  }
  if (status != 0) {
    if (flash_status != NULL) *flash_status = status;
    return CALSTORE_FLASH_ERROR;
  }
  if (memcmp(flash->read(flash->context, layout->address[target]), page, sizeof page) !=
      0) {
    return CALSTORE_VERIFY_FAILED;
  }
  return CALSTORE_OK;
}

CalstoreStatus calstore_clear(const CalstoreFlash* flash, const CalstoreLayout* layout,
                              int* flash_status) {
  for (int slot = 0; slot < 2; ++slot) {
    const int status = flash->erase(flash->context, layout->sector[slot]);
    if (status != 0) {
      if (flash_status != NULL) *flash_status = status;
      return CALSTORE_FLASH_ERROR;
    }
  }
  return CALSTORE_OK;
}

const char* calstore_status_name(CalstoreStatus status) {
  switch (status) {
    case CALSTORE_OK:
      return "ok";
    case CALSTORE_EMPTY:
      return "no calibration stored";
    case CALSTORE_TORN:
      return "torn record (a write was cut)";
    case CALSTORE_OLD_VERSION:
      return "record of another version";
    case CALSTORE_INVALID:
      return "record is not a valid calibration";
    case CALSTORE_FLASH_ERROR:
      return "flash erase or write failed";
    case CALSTORE_VERIFY_FAILED:
      return "flash read-back differs";
  }
  return "unknown";
}
