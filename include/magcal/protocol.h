/* The serial line protocol between a magnetometer streamer (our LPC1768 firmware, or any
 * board) and magcal_log. C-compatible: the firmware includes this header too.
 *
 * Lines end in LF or CRLF and are at most MAGCAL_PROTOCOL_MAX_LINE bytes, terminator
 * excluded. Four kinds:
 *   "MagX,MagY,MagZ"                    plain sample, e.g. "-12.34,5.60,-40.15"
 *   "$MAG,<seq>,<x>,<y>,<z>*<HH>"       framed sample: seq is a decimal uint32 that
 *                                        increments by one per sample (wrapping), HH is
 *                                        the XOR of every byte between '$' and '*', as
 *                                        two upper-case hex digits (as NMEA 0183)
 *   "# text"                            device message, shown to the user, not data
 *   "$CALP,...*HH" "$CALR,..." "$CALB,..." "$CALW,..."
 *                                        on-device calibration: progress, result,
 *                                        offset and field, soft iron (protocol 2,
 *                                        magcal_cal_line below)
 *   "$IMU,<seq>,<ax>,<ay>,<az>,<gx>,<gy>,<gz>*HH"
 *                                        accelerometer (m/s^2) and gyroscope (rad/s)
 *                                        of the $MAG line with the same seq, sent just
 *                                        before it (protocol 3, magcal_inertial below)
 * Sample values are decimal numbers in the device's units (uT for our firmware): an
 * optional sign, digits with an optional fraction, an optional exponent ("1.5e2"), at
 * most MAGCAL_PROTOCOL_MAX_VALUE in magnitude. Plain lines may have spaces or tabs around
 * each value; a framed line's body must not (the checksum covers it byte for byte).
 * Whitespace before the leading '$' or '#' and after the checksum is ignored.
 *
 * Full grammar and rationale: docs/protocol.md.
 */
#ifndef MAGCAL_PROTOCOL_H_
#define MAGCAL_PROTOCOL_H_

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define MAGCAL_PROTOCOL_MAX_LINE 120

/* Protocol version. 1: samples and messages. 2: adds the on-device calibration lines
 * ($CAL...) and the commands that drive them (s start, e end and fit, z clear, g get;
 * docs/protocol.md). 3: adds the $IMU line, the accelerometer and gyroscope of a
 * framed sample. Earlier versions' lines parse as before. Our firmware names its version
 * in its start-up message ("protocol 3"). */
#define MAGCAL_PROTOCOL_VERSION 3

/* Largest accepted |value|, device units. 1e6 holds any real field in uT, mG, nT or
 * 16-bit counts, and keeps the formatter's integer hundredths inside int32 (1e8). */
#define MAGCAL_PROTOCOL_MAX_VALUE 1000000.0f

/* Longest line the format functions write: "$MAG,4294967295," + 3 x "-1000000.00" + 2
 * commas + "*HH\r\n" = 56 bytes. A buffer of this many bytes plus one for the NUL
 * always suffices for either format. */
#define MAGCAL_PROTOCOL_MAX_FORMATTED 56

typedef enum {
  MAGCAL_LINE_SAMPLE = 0,   /* plain or framed sample; see has_seq */
  MAGCAL_LINE_MESSAGE,      /* "# ..." device message */
  MAGCAL_LINE_EMPTY,        /* empty or whitespace only */
  MAGCAL_LINE_BAD_SYNTAX,   /* not a sample, not a message: garbage */
  MAGCAL_LINE_BAD_CHECKSUM, /* framed, but the checksum does not match */
  MAGCAL_LINE_BAD_VALUE,    /* a value is not finite or out of range */
  MAGCAL_LINE_TOO_LONG,     /* longer than MAGCAL_PROTOCOL_MAX_LINE */
  MAGCAL_LINE_PARTIAL,      /* a proper prefix of a valid sample line: cut short on
                               the wire (a plain line cut inside its last value still
                               parses as a sample: only the framed form detects that) */
  MAGCAL_LINE_CALIBRATION,  /* "$CAL...": an on-device calibration line (protocol 2);
                               magcal_protocol_parse_calibration() reads it */
  MAGCAL_LINE_INERTIAL      /* "$IMU...": accelerometer and gyroscope (protocol 3);
                               magcal_protocol_parse_inertial() reads it */
} magcal_line_kind;

typedef struct {
  float x, y, z; /* sample, device units (uT) */
  uint32_t seq;  /* sequence number, when has_seq */
  int has_seq;   /* 1 for a framed line, 0 for a plain one */
} magcal_sample;

/* Classifies and parses one line without its terminator (a trailing '\r' is ignored).
 * `line` need not be NUL terminated and may hold any bytes, NUL included. Fills *sample
 * only for MAGCAL_LINE_SAMPLE (sample may be NULL to classify only). Order of checks:
 * too long; empty; message; then for a framed line the checksum before the body, so a
 * corrupted frame reads as a bad checksum and a frame cut before "*HH" as partial. */
magcal_line_kind magcal_protocol_parse(const char* line, size_t length,
                                       magcal_sample* sample);

/* XOR of `length` bytes. */
uint8_t magcal_protocol_checksum(const char* bytes, size_t length);

/* Format a line with "\r\n" into buffer (capacity bytes, NUL terminated), with two
 * decimals (0.01 uT), rounded half away from zero; "-0.00" is written "0.00". No printf,
 * no floats beyond multiply and round: fit for firmware. Parsing the text gives back the
 * float exactly for |value| < 65536 (beyond, float lacks bits for every hundredth).
 * Return the length written without the NUL, or 0 if it does not fit or a value is not
 * finite or exceeds MAGCAL_PROTOCOL_MAX_VALUE (then buffer is left unchanged). */
size_t magcal_protocol_format_plain(char* buffer, size_t capacity, float x, float y,
                                    float z);
size_t magcal_protocol_format_framed(char* buffer, size_t capacity, uint32_t seq, float x,
                                     float y, float z);

/* ---- On-device calibration lines (protocol 2) ----------------------------------------
 *
 *   $CALP,<samples>,<covered>,<cells>*HH               progress of a run: samples fitted
 *                                                      so far, coverage cells visited
 *   $CALR,<origin>,<status>,<samples>,<covered>,<cells>,<heading error>*HH
 *                                                      a result: origin "run" (just
 *                                                      fitted), "stored" (in flash) or
 *                                                      "compiled" (compiled in); status a
 *                                                      word, "ok" or why not (below);
 *                                                      heading error in degrees, 3
 *                                                      decimals (predicted RMS)
 *   $CALB,<bx>,<by>,<bz>,<field>*HH                    offset b and field strength,
 *                                                      device units, 3 decimals
 *   $CALW,<w00>,<w01>,<w02>,<w11>,<w12>,<w22>*HH       soft iron W (upper triangle,
 *                                                      symmetric), 6 decimals
 * A result with a calibration (status ok) is followed by its $CALB and $CALW lines. The
 * model is the library's: h = W (m - b), b subtracted (include/magcal/calibration.h). */
typedef enum {
  MAGCAL_CAL_PROGRESS = 0, /* $CALP */
  MAGCAL_CAL_RESULT,       /* $CALR */
  MAGCAL_CAL_OFFSET,       /* $CALB */
  MAGCAL_CAL_SOFT_IRON     /* $CALW */
} magcal_cal_type;

typedef enum {
  MAGCAL_CAL_FROM_RUN = 0, /* "run" */
  MAGCAL_CAL_FROM_FLASH,   /* "stored" */
  MAGCAL_CAL_COMPILED_IN   /* "compiled" */
} magcal_cal_origin;

/* The words of a result's status: the device fit's statuses (the library's FitStatus). */
typedef enum {
  MAGCAL_CAL_OK = 0,                 /* "ok" */
  MAGCAL_CAL_NONE,                   /* "none": no calibration (nothing stored) */
  MAGCAL_CAL_TOO_FEW_SAMPLES,        /* "too-few-samples" */
  MAGCAL_CAL_DEGENERATE,             /* "degenerate" */
  MAGCAL_CAL_NOT_ELLIPSOID,          /* "not-ellipsoid" */
  MAGCAL_CAL_NO_CONVERGENCE,         /* "no-convergence" */
  MAGCAL_CAL_ILL_CONDITIONED,        /* "ill-conditioned" */
  MAGCAL_CAL_HEADING_ERROR_TOO_LARGE /* "heading-error-too-large" */
} magcal_cal_status;

typedef struct {
  magcal_cal_type type;
  /* PROGRESS and RESULT. */
  uint32_t samples;
  uint32_t cells_covered;
  uint32_t cells;
  /* RESULT. */
  magcal_cal_origin origin;
  magcal_cal_status status;
  float heading_error_deg;
  /* OFFSET: bx, by, bz, field strength; SOFT_IRON: w00, w01, w02, w11, w12, w22. */
  float values[6];
} magcal_cal_line;

/* As magcal_protocol_parse(), and for MAGCAL_LINE_CALIBRATION fills *out (may be NULL).
 * A $CAL line whose checksum holds but whose fields do not parse is BAD_SYNTAX; one with
 * a value out of range is BAD_VALUE. */
magcal_line_kind magcal_protocol_parse_calibration(const char* line, size_t length,
                                                   magcal_cal_line* out);

/* Formats *line as its "$CAL...*HH\r\n" line; returns its length without the NUL, or 0
 * when it does not fit in capacity or a value cannot be written (not finite; beyond
 * MAGCAL_PROTOCOL_MAX_VALUE; W beyond +-4294 at 6 decimals, b and field at 3). */
size_t magcal_protocol_format_calibration(char* buffer, size_t capacity,
                                          const magcal_cal_line* line);

/* Writes `value` with `decimals` (0..6) decimals as the lines do (rounded half away from
 * zero, no "-0"), NUL terminated; returns the length, or 0 when it does not fit or cannot
 * be written (see magcal_protocol_format_calibration). For device messages. */
size_t magcal_protocol_format_number(char* buffer, size_t capacity, float value,
                                     int decimals);

/* The words, e.g. "ill-conditioned", "stored"; "unknown" outside the enums. */
const char* magcal_cal_status_name(magcal_cal_status status);
const char* magcal_cal_origin_name(magcal_cal_origin origin);

/* ---- Accelerometer and gyroscope (protocol 3) -----------------------------------------
 *
 *   $IMU,<seq>,<ax>,<ay>,<az>,<gx>,<gy>,<gz>*HH
 *
 * The accelerometer (specific force, m/s^2, 3 decimals) and the gyroscope (rad/s, 4
 * decimals) read with the magnetometer sample of the $MAG line that has the same seq,
 * in the same axes as that sample, sent just before it. Units are fixed (SI), unlike
 * $MAG's. |a| <= MAGCAL_PROTOCOL_MAX_ACCEL, |w| <= MAGCAL_PROTOCOL_MAX_GYRO per axis;
 * beyond, or not finite, is a bad value. */
#define MAGCAL_PROTOCOL_MAX_ACCEL 1000.0f /* m/s^2, about 100 g */
#define MAGCAL_PROTOCOL_MAX_GYRO 100.0f   /* rad/s, about 5700 deg/s */
/* Longest $IMU line formatted: "$IMU,4294967295," + 6 x "-1000.000" or "-100.0000" + 5
 * commas + "*HH\r\n" = 80 bytes (plus one for the NUL). */
#define MAGCAL_PROTOCOL_MAX_INERTIAL_FORMATTED 80

typedef struct {
  uint32_t seq;   /* the seq of the $MAG line it belongs to */
  float accel[3]; /* m/s^2 */
  float gyro[3];  /* rad/s */
} magcal_inertial;

/* As magcal_protocol_parse(), and for MAGCAL_LINE_INERTIAL fills *out (may be NULL). */
magcal_line_kind magcal_protocol_parse_inertial(const char* line, size_t length,
                                                magcal_inertial* out);

/* Formats *inertial as its "$IMU...*HH\r\n" line; returns its length without the NUL,
 * or 0 (buffer untouched) when it does not fit in capacity or a value is not finite or
 * out of range. */
size_t magcal_protocol_format_inertial(char* buffer, size_t capacity,
                                       const magcal_inertial* inertial);

/* A short name for a line kind, e.g. "bad checksum"; BAD_SYNTAX is "garbage".
 * Never NULL ("unknown" for a value outside the enum). */
const char* magcal_line_kind_name(magcal_line_kind kind);

#ifdef __cplusplus
}
#endif

#endif /* MAGCAL_PROTOCOL_H_ */
