/* The firmware's main loop logic, hardware independent: bring the sensor up (with
 * retries), read it at the sample clock, scale, optionally calibrate, format a line.
 *
 * The caller owns the clock and the serial port. Call streamer_step() often (every pass
 * of the main loop; at least once per millisecond) with the time in ms; send each line it
 * returns. Feed received characters to streamer_command(). Drive the LED from
 * streamer_led(). No heap; one Streamer holds all state.
 *
 * Output lines follow include/magcal/protocol.h: samples as "x,y,z" or
 * "$MAG,seq,x,y,z*HH" in uT with two decimals, device messages as "# ...". With framed
 * lines and `inertial` on, each $MAG line follows an "$IMU,seq,ax,ay,az,gx,gy,gz*HH" line
 * of the same seq: the accelerometer (m/s^2) and gyroscope (rad/s) read with that sample,
 * in the AK8963's axes as the magnetometer (protocol 3). Errors:
 * "# error: ..." naming the failed step and what to check, repeated every
 * retry_period_ms while the sensor does not come up.
 *
 * Commands (one character each): 'c' toggles calibrated output, 'f' toggles framed and
 * plain lines, 'i' toggles the $IMU lines, 'r' restarts the sensor bring-up, '?' prints a
 * status line. With an on-device calibration attached (streamer_set_calrun, calrun.h):
 * 's' starts a calibration run, 'e' ends it and fits, 'z' clears the stored calibration,
 * 'g' reports the one that applies (protocol 2, include/magcal/protocol.h).
 */
#ifndef MAGCAL_FIRMWARE_STREAMER_H_
#define MAGCAL_FIRMWARE_STREAMER_H_

#include <stddef.h>
#include <stdint.h>

#include "calibration.h"
#include "calrun.h"
#include "magcal/protocol.h"
#include "mpu9250.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Longest line streamer_step() writes, with "\r\n" and the NUL. */
#define STREAMER_LINE_CAPACITY (MAGCAL_PROTOCOL_MAX_LINE + 3)
/* Messages that can wait for streamer_step(): a run's result takes five. */
#define STREAMER_PENDING_LINES 6

typedef struct {
  /* ms between samples. 10: 100 Hz, the AK8963's continuous mode 2 rate. */
  uint32_t sample_period_ms;
  /* ms past a sample's due time without ST1.DRDY before the sensor is declared stopped
   * and brought up again. 50: five sample periods, far beyond the AK8963's 10 ms. */
  uint32_t data_ready_timeout_ms;
  /* Failed reads in a row before the sensor is declared lost. 3: one glitch is noise. */
  uint32_t max_read_failures;
  /* ms between bring-up attempts, and so between repeated error lines. 1000: often enough
   * to notice a reconnected sensor, rare enough to read. */
  uint32_t retry_period_ms;
  /* 1: framed "$MAG,seq,x,y,z*HH" lines (sequence and checksum let magcal_log count lost
   * or corrupted lines); 0: the thesis's plain "x,y,z". */
  int framed;
  /* 1: apply the calibration before formatting; 0: raw (ASA-adjusted) uT. */
  int calibrated;
  /* 1: with framed lines, an $IMU line (accelerometer and gyroscope) before each $MAG;
   * 0: $MAG only, as protocol 2. Plain lines never carry them. */
  int inertial;
  Mpu9250Settings sensor;
} StreamerSettings;

extern const StreamerSettings kDefaultStreamerSettings;

/* Why the sensor is not streaming; the value is also the LED blink count. */
typedef enum {
  STREAMER_ERROR_NONE = 0,
  STREAMER_ERROR_IMU_MISSING = 2,  /* MPU-9250 does not answer */
  STREAMER_ERROR_IMU_WRONG_ID = 3, /* WHO_AM_I not 0x71/0x73 */
  STREAMER_ERROR_MAG_MISSING = 4,  /* AK8963 does not answer after BYPASS_EN */
  STREAMER_ERROR_MAG_WRONG_ID = 5, /* WIA not 0x48, or CNTL1 not accepted */
  STREAMER_ERROR_MAG_STOPPED =
      6 /* was streaming, then no data or repeated bus failures */
} StreamerError;

typedef struct {
  uint32_t samples;       /* sample lines produced */
  uint32_t overflows;     /* samples dropped for ST2.HOFL */
  uint32_t overruns;      /* samples the AK8963 skipped before we read (ST1.DOR) */
  uint32_t read_failures; /* failed sample transfers (magnetometer, accel + gyro) */
  uint32_t not_formatted; /* samples the line formatter refused */
  uint32_t attempts;      /* bring-up attempts */
  uint32_t recoveries;    /* bus recoveries (nine clocks + STOP) */
} StreamerCounters;

typedef struct {
  StreamerSettings settings;
  const I2cBus* bus;
  const FirmwareCalibration* calibration; /* NULL: calibrated output unavailable */
  Calrun* calrun; /* the on-device calibration, or NULL (then `calibration` applies) */
  Mpu9250 device;
  int running;         /* 1 while streaming */
  StreamerError error; /* last failure, NONE while streaming */
  Mpu9250Status last_status;
  uint32_t next_attempt_ms; /* next bring-up attempt */
  uint32_t next_sample_ms;  /* due time of the next sample */
  uint32_t last_poll_ms;    /* ST1 is polled at most once per ms */
  int polled;               /* last_poll_ms is valid */
  int waiting_for_data;     /* the due sample was polled and DRDY was clear */
  uint32_t read_failures_in_row;
  uint32_t next_overflow_report_ms;
  uint32_t seq; /* sequence number of the next framed line */
  StreamerCounters counters;
  /* The $MAG line of a sample whose $IMU line went out first: the next line sent. */
  char held[STREAMER_LINE_CAPACITY];
  size_t held_length;
  /* Messages waiting to be sent, oldest first (a status report takes two). */
  char pending[STREAMER_PENDING_LINES][STREAMER_LINE_CAPACITY];
  size_t pending_length[STREAMER_PENDING_LINES];
  int pending_count;
} Streamer;

/* Starts in bring-up; the first attempt happens at the first streamer_step(). `bus` and
 * `calibration` (may be NULL) must outlive the streamer. */
void streamer_init(Streamer* streamer, const I2cBus* bus,
                   const FirmwareCalibration* calibration,
                   const StreamerSettings* settings, uint32_t now_ms);

/* Attaches the on-device calibration (may be NULL): it then decides which calibration
 * applies, and the commands s, e, z, g drive it. `calrun` must outlive the streamer. */
void streamer_set_calrun(Streamer* streamer, Calrun* calrun);

/* Does the work due at now_ms and writes at most one line ("...\r\n", NUL terminated) to
 * `line` (capacity >= STREAMER_LINE_CAPACITY). Returns its length, or 0 for no line. May
 * block for a bring-up (about 110 ms) but never longer: every bus wait has a timeout. */
size_t streamer_step(Streamer* streamer, uint32_t now_ms, char* line, size_t capacity);

/* Handles one received character (see the command list above); a reply, if any, is the
 * next line streamer_step() returns. */
void streamer_command(Streamer* streamer, char command);

/* 1 when the LED should be lit at now_ms: a 50 ms blink every second while streaming;
 * while failing, `error` short flashes then a pause (blink code, see StreamerError). */
int streamer_led(const Streamer* streamer, uint32_t now_ms);

#ifdef __cplusplus
}
#endif

#endif /* MAGCAL_FIRMWARE_STREAMER_H_ */
