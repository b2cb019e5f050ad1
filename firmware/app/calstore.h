/* The calibration kept in flash across resets: one record of magic, version, sequence,
 * the calibration and what the fit said about it, and a CRC-32.
 *
 * Two flash sectors take turns ("ping-pong"): a save erases and writes the sector that
 * does not hold the newest record, then reads it back, so a power cut at any moment
 * leaves either the old record or the new one intact, never neither. Loading takes the
 * valid record with the larger sequence number. A blank sector, a torn record (a cut
 * during the write or the erase: the CRC fails), a record of another version, or one
 * whose numbers are not a calibration count as no record; with neither sector holding a
 * valid one the device has "no calibration". Clear erases both sectors. A version 1
 * record (firmware before the alignment) still loads, with aligned = 0 (R = I).
 *
 * Hardware independent: the flash is reached through CalstoreFlash (on the LPC1768, the
 * IAP ROM calls of firmware/lpc1768/iap.h; in the host tests, a simulated flash).
 * Record layout (little-endian, at the start of its sector, padded with 0xFF to the
 * 256-byte page that the IAP writes at a minimum), version 2:
 *   0  u32 magic 0x4C41434D ("MCAL")   4  u16 version (2)   6  u16 length (116)
 *   8  u32 sequence                    12 13 x f32 calibration (offset, W row-major,
 *                                          field strength; calibration.h)
 *   64 u32 aligned (0 or 1)            68 9 x f32 alignment R, row-major
 *   104 f32 predicted heading error, deg  108 f32 coverage  112 u32 samples fitted
 *   116 u32 CRC-32 (IEEE 802.3, as zlib) of bytes 0..115
 * Version 1 (read, never written): bytes 0..63 as above with version 1 and length 76,
 * then 64 f32 heading error, 68 f32 coverage, 72 u32 samples, 76 u32 CRC of 0..75.
 */
#ifndef MAGCAL_FIRMWARE_CALSTORE_H_
#define MAGCAL_FIRMWARE_CALSTORE_H_

#include <stdint.h>

#include "calibration.h"

#ifdef __cplusplus
extern "C" {
#endif

#define CALSTORE_MAGIC 0x4C41434Du
#define CALSTORE_VERSION 2u
/* The layout before the alignment: still loaded (calstore_load). */
#define CALSTORE_VERSION_1 1u
#define CALSTORE_VERSION_1_LENGTH 76u
/* The smallest amount the IAP "Copy RAM to flash" command writes (UM10360 ch. 32). */
#define CALSTORE_PAGE_BYTES 256u

typedef struct {
  uint32_t magic;
  uint16_t version;
  uint16_t length; /* bytes covered by the CRC */
  uint32_t sequence;
  FirmwareCalibration calibration;
  float predicted_heading_error_deg;
  float coverage;
  uint32_t samples;
  uint32_t crc;
} CalstoreRecord;

/* The flash operations the store needs. Each returns 0 or a nonzero status (on the
 * LPC1768, the IAP status code). */
typedef struct {
  /* Erases flash sector `sector` (prepare, then erase). */
  int (*erase)(void* context, uint32_t sector);
  /* Writes `bytes` (a multiple of 256) from word-aligned RAM to flash at `address`, a
   * 256-byte boundary inside sector `sector` (prepare, then copy RAM to flash). */
  int (*program)(void* context, uint32_t sector, uint32_t address, const uint32_t* data,
                 uint32_t bytes);
  /* Where flash `address` can be read (the flash is memory mapped). */
  const uint8_t* (*read)(void* context, uint32_t address);
  void* context;
} CalstoreFlash;

/* The two sectors and their start addresses. */
typedef struct {
  uint32_t sector[2];
  uint32_t address[2];
} CalstoreLayout;

/* The LPC1768's last two sectors, 28 (0x70000) and 29 (0x78000), 32 KB each (UM10360
 * ch. 32: sectors 0-15 are 4 KB, 16-29 are 32 KB, 512 KB in all): far above the
 * firmware image, which stays below 64 KB. */
extern const CalstoreLayout kDefaultCalstoreLayout;

typedef enum {
  CALSTORE_OK = 0,
  CALSTORE_EMPTY,         /* no record: both sectors blank (or never written) */
  CALSTORE_TORN,          /* a record whose CRC fails: a write or erase was cut */
  CALSTORE_OLD_VERSION,   /* a record of a layout version other than 1 and 2 */
  CALSTORE_INVALID,       /* the CRC holds but the numbers are not a calibration */
  CALSTORE_FLASH_ERROR,   /* erase or program failed (see the status it returned) */
  CALSTORE_VERIFY_FAILED, /* the record read back differs from what was written */
} CalstoreStatus;

/* The newest valid record into *record (CALSTORE_OK), else what the sectors held: TORN,
 * OLD_VERSION or INVALID when either sector held such a record, EMPTY when both are
 * blank. Never fails otherwise. */
CalstoreStatus calstore_load(const CalstoreFlash* flash, const CalstoreLayout* layout,
                             CalstoreRecord* record);

/* Writes a new record (sequence one above the newest) to the sector that does not hold
 * the newest valid record, and reads it back. *flash_status (may be NULL) gets the
 * flash operation's status on CALSTORE_FLASH_ERROR. Blocks for the erase (about 100 ms
 * for a 32 KB sector) and the write (about 1 ms). */
CalstoreStatus calstore_save(const CalstoreFlash* flash, const CalstoreLayout* layout,
                             const FirmwareCalibration* calibration,
                             float predicted_heading_error_deg, float coverage,
                             uint32_t samples, int* flash_status);

/* Erases both sectors: the device then has no calibration. */
CalstoreStatus calstore_clear(const CalstoreFlash* flash, const CalstoreLayout* layout,
                              int* flash_status);

/* CRC-32 (IEEE 802.3, reflected, initial and final XOR 0xFFFFFFFF: zlib's crc32). */
uint32_t calstore_crc32(const void* data, uint32_t bytes);

/* 1 when the numbers are a usable calibration: finite, field strength > 0, W symmetric
 * and positive definite, aligned 0 or 1 and, when 1, R a rotation (orthonormal to 1e-4,
 * float rounding of the header's 9 digits with margin; det > 0). */
int calstore_calibration_valid(const FirmwareCalibration* calibration);

const char* calstore_status_name(CalstoreStatus status);

#ifdef __cplusplus
}
#endif

#endif /* MAGCAL_FIRMWARE_CALSTORE_H_ */
