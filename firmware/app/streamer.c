#include "streamer.h"

#include <string.h>

#include "text.h"

const StreamerSettings kDefaultStreamerSettings = {
    10,                                /* sample_period_ms */
    50,                                /* data_ready_timeout_ms */
    3,                                 /* max_read_failures */
    1000,                              /* retry_period_ms */
    1,                                 /* framed */
    0,                                 /* calibrated */
    1,                                 /* inertial */
    {MPU9250_ADDRESS_AD0_LOW, 100, 1}, /* sensor: kDefaultMpu9250Settings */
};

/* Times wrap after 49 days; compare by signed difference. */
static int time_reached(uint32_t now_ms, uint32_t due_ms) {
  return (int32_t)(now_ms - due_ms) >= 0;
}

/* Starts a message in the next pending slot (the last one is reused when all are taken);
 * finish it with message_end(). */
static Text message_begin(Streamer* streamer, const char* prefix) {
  const int slot = streamer->pending_count < STREAMER_PENDING_LINES
                       ? streamer->pending_count
                       : STREAMER_PENDING_LINES - 1;
  /* Room for MAGCAL_PROTOCOL_MAX_LINE characters; message_end() adds "\r\n". */
  Text text = {streamer->pending[slot], MAGCAL_PROTOCOL_MAX_LINE + 1, 0};
  text.data[0] = '\0';
  text_append(&text, prefix);
  return text;
}

static void message_end(Streamer* streamer, Text* text) {
  const int slot = (int)(text->data - streamer->pending[0]) / STREAMER_LINE_CAPACITY;
  text->data[text->length++] = '\r';
  text->data[text->length++] = '\n';
  text->data[text->length] = '\0';
  streamer->pending_length[slot] = text->length;
  streamer->pending_count = slot + 1;
}

static size_t take_pending(Streamer* streamer, char* line, size_t capacity) {
  if (streamer->pending_count == 0) return 0;
  const size_t length = streamer->pending_length[0];
  size_t written = 0;
  if (length + 1 <= capacity) {
    memcpy(line, streamer->pending[0], length + 1);
    written = length;
  }
  for (int i = 1; i < streamer->pending_count; ++i) {
    memcpy(streamer->pending[i - 1], streamer->pending[i], STREAMER_LINE_CAPACITY);
    streamer->pending_length[i - 1] = streamer->pending_length[i];
  }
  --streamer->pending_count;
  return written;
}

/* The calibration that applies: the run's when one is attached. */
static const FirmwareCalibration* active_calibration(const Streamer* streamer) {
  return streamer->calrun != NULL ? calrun_active(streamer->calrun)
                                  : streamer->calibration;
}

/* $IMU lines go with framed $MAG lines only: they pair by seq. */
static int sends_inertial(const Streamer* streamer) {
  return streamer->settings.framed && streamer->settings.inertial;
}

static int calibrating(const Streamer* streamer) {
  return streamer->calrun != NULL && streamer->calrun->running;
}

/* CalrunSink: a run's lines join the pending messages. */
static void queue_line(void* context, const char* line) {
  Streamer* streamer = (Streamer*)context;
  Text text = message_begin(streamer, line);
  message_end(streamer, &text);
}

void streamer_set_calrun(Streamer* streamer, Calrun* calrun) {
  streamer->calrun = calrun;
  if (active_calibration(streamer) == NULL) streamer->settings.calibrated = 0;
}

void streamer_init(Streamer* streamer, const I2cBus* bus,
                   const FirmwareCalibration* calibration,
                   const StreamerSettings* settings, uint32_t now_ms) {
  memset(streamer, 0, sizeof *streamer);
  streamer->settings = *settings;
  streamer->bus = bus;
  streamer->calibration = calibration;
  if (calibration == NULL) streamer->settings.calibrated = 0;
  streamer->next_attempt_ms = now_ms;
  streamer->last_status = MPU9250_OK;
}

static StreamerError error_for(Mpu9250Status status) {
  switch (status) {
    case MPU9250_IMU_NOT_RESPONDING:
      return STREAMER_ERROR_IMU_MISSING;
    case MPU9250_IMU_WRONG_ID:
      return STREAMER_ERROR_IMU_WRONG_ID;
    case MPU9250_MAG_NOT_RESPONDING:
      return STREAMER_ERROR_MAG_MISSING;
    case MPU9250_MAG_WRONG_ID:
    case MPU9250_MAG_MODE_FAILED:
      return STREAMER_ERROR_MAG_WRONG_ID;
    default:
      return STREAMER_ERROR_MAG_STOPPED;
  }
}

/* "# error: <what failed>; <what to check>; retry N" */
static void report_bring_up_failure(Streamer* streamer, Mpu9250Status status) {
  const Mpu9250* device = &streamer->device;
  Text text = message_begin(streamer, "# error: ");
  switch (status) {
    case MPU9250_IMU_NOT_RESPONDING:
      text_append(&text, "MPU-9250 not answering at ");
      text_append_hex8(&text, streamer->settings.sensor.imu_address);
      text_append(&text, " (");
      text_append(&text, i2c_status_name(device->bus_status));
      text_append(&text, "); check power, p28/p27, pull-ups");
      break;
    case MPU9250_IMU_WRONG_ID:
      text_append(&text, "MPU-9250 WHO_AM_I is ");
      text_append_hex8(&text, device->who_am_i);
      text_append(&text, ", expected 0x71 or 0x73; not an MPU-9250?");
      break;
    case MPU9250_MAG_NOT_RESPONDING:
      text_append(&text, "AK8963 not answering at 0x0C after BYPASS_EN (");
      text_append(&text, i2c_status_name(device->bus_status));
      text_append(&text, ")");
      break;
    case MPU9250_MAG_WRONG_ID:
      text_append(&text, "AK8963 WIA is ");
      text_append_hex8(&text, device->wia);
      text_append(&text, ", expected 0x48; an MPU-6500 has no magnetometer");
      break;
    case MPU9250_MAG_MODE_FAILED:
      text_append(&text, "AK8963 CNTL1 reads ");
      text_append_hex8(&text, device->cntl1);
      text_append(&text, " after writing 0x16");
      break;
    default:
      text_append(&text, mpu9250_status_name(status));
      break;
  }
  text_append(&text, "; retry ");
  text_append_u32(&text, streamer->counters.attempts);
  message_end(streamer, &text);
}

static void report_started(Streamer* streamer) {
  const Mpu9250* device = &streamer->device;
  Text text = message_begin(streamer, "# magcal firmware: MPU-9250 WHO_AM_I ");
  text_append_hex8(&text, device->who_am_i);
  text_append(&text, ", AK8963 ASA ");
  for (int axis = 0; axis < 3; ++axis) {
    if (axis > 0) text_append(&text, " ");
    text_append_u32(&text, device->asa[axis]);
  }
  text_append(&text, "; ");
  text_append_u32(&text, 1000u / streamer->settings.sample_period_ms);
  text_append(&text, " Hz, ");
  text_append(&text, streamer->settings.framed ? "framed" : "plain");
  text_append(&text, sends_inertial(streamer) ? " + imu" : "");
  text_append(&text, streamer->settings.calibrated ? ", calibrated uT" : ", raw uT");
  text_append(&text, "; protocol ");
  text_append_u32(&text, MAGCAL_PROTOCOL_VERSION);
  message_end(streamer, &text);
  if (streamer->calrun != NULL) {
    CalrunSink sink = {queue_line, streamer};
    calrun_describe(streamer->calrun, &sink);
  }
}

static void try_bring_up(Streamer* streamer, uint32_t now_ms) {
  const I2cBus* bus = streamer->bus;
  if (streamer->counters.attempts > 0) {
    /* A failed attempt may have left a slave holding SDA low mid-byte. */
    bus->recover(bus->context);
    ++streamer->counters.recoveries;
  }
  ++streamer->counters.attempts;
  const Mpu9250Status status =
      mpu9250_init(&streamer->device, bus, &streamer->settings.sensor);
  streamer->last_status = status;
  if (status == MPU9250_OK) {
    streamer->running = 1;
    streamer->error = STREAMER_ERROR_NONE;
    streamer->read_failures_in_row = 0;
    streamer->polled = 0;
    streamer->waiting_for_data = 0;
    /* now_ms predates the blocking bring-up; sample() re-phases on its first poll. */
    streamer->next_sample_ms = now_ms + streamer->settings.sample_period_ms;
    report_started(streamer);
  } else {
    streamer->error = error_for(status);
    streamer->next_attempt_ms = now_ms + streamer->settings.retry_period_ms;
    report_bring_up_failure(streamer, status);
  }
}

static void declare_stopped(Streamer* streamer, uint32_t now_ms, const char* why) {
  streamer->running = 0;
  streamer->error = STREAMER_ERROR_MAG_STOPPED;
  streamer->next_attempt_ms = now_ms;
  Text text = message_begin(streamer, "# error: AK8963 ");
  text_append(&text, why);
  text_append(&text, "; recovering the bus and restarting");
  message_end(streamer, &text);
}

/* The $IMU line of the sample about to be sent as `seq`, in the AK8963's axes (X = accel
 * Y, Y = accel X, Z = -accel Z, mpu9250.h), into `line`; 0 when the read or the format
 * fails (the sample then goes out without it). */
static size_t format_inertial(Streamer* streamer, uint32_t seq, char* line,
                              size_t capacity) {
  Mpu9250Inertial reading;
  magcal_inertial inertial;
  if (mpu9250_read_inertial(&streamer->device, streamer->bus, &reading) != MPU9250_OK) {
    ++streamer->counters.read_failures;
    return 0;
  }
  inertial.seq = seq;
  inertial.accel[0] = reading.accel_mps2[1];
  inertial.accel[1] = reading.accel_mps2[0];
  inertial.accel[2] = -reading.accel_mps2[2];
  inertial.gyro[0] = reading.gyro_radps[1];
  inertial.gyro[1] = reading.gyro_radps[0];
  inertial.gyro[2] = -reading.gyro_radps[2];
  return magcal_protocol_format_inertial(line, capacity, &inertial);
}

static size_t format_sample(Streamer* streamer, const float field_uT[3], char* line,
                            size_t capacity) {
  float out[3] = {field_uT[0], field_uT[1], field_uT[2]};
  const FirmwareCalibration* calibration = active_calibration(streamer);
  if (calibrating(streamer)) {
    /* The run fits raw samples, and streams them raw so that a host fit of the same
     * lines can be compared with the device's. */
    calrun_add(streamer->calrun, field_uT);
  } else if (streamer->settings.calibrated && calibration != NULL) {
    calibration_apply(calibration, field_uT, out);
  }
  size_t length;
  if (streamer->settings.framed) {
    length = magcal_protocol_format_framed(line, capacity, streamer->seq, out[0], out[1],
                                           out[2]);
  } else {
    length = magcal_protocol_format_plain(line, capacity, out[0], out[1], out[2]);
  }
  if (length == 0) {
    ++streamer->counters.not_formatted;
    return 0;
  }
  ++streamer->counters.samples;
  if (sends_inertial(streamer) && length < sizeof streamer->held) {
    /* The $IMU line first, its $MAG line held for the next step. */
    const size_t inertial_length =
        format_inertial(streamer, streamer->seq, streamer->held, sizeof streamer->held);
    if (inertial_length > 0 && inertial_length < capacity) {
      char swap[STREAMER_LINE_CAPACITY];
      memcpy(swap, line, length + 1);
      memcpy(line, streamer->held, inertial_length + 1);
      memcpy(streamer->held, swap, length + 1);
      streamer->held_length = length;
      length = inertial_length;
    }
  }
  ++streamer->seq;
  return length;
}

/* One poll of a due sample. Returns a line length (sample or message) or 0. */
static size_t sample(Streamer* streamer, uint32_t now_ms, char* line, size_t capacity) {
  const StreamerSettings* settings = &streamer->settings;
  if (!time_reached(now_ms, streamer->next_sample_ms)) return 0;
  if (streamer->polled && streamer->last_poll_ms == now_ms) return 0;
  if (!streamer->waiting_for_data &&
      time_reached(now_ms, streamer->next_sample_ms + settings->sample_period_ms)) {
    /* More than a period late on the first poll (after a blocking bring-up, whose start
     * time the schedule was set from): the wait for DRDY starts now. */
    streamer->next_sample_ms = now_ms;
  }
  streamer->polled = 1;
  streamer->last_poll_ms = now_ms;

  Mpu9250Sample reading;
  const Mpu9250Status status =
      mpu9250_read_magnetometer(&streamer->device, streamer->bus, &reading);
  streamer->last_status = status;
  if (status == MPU9250_BUS_FAILED) {
    ++streamer->counters.read_failures;
    if (++streamer->read_failures_in_row >= settings->max_read_failures) {
      declare_stopped(streamer, now_ms, "reads keep failing on the bus");
      return take_pending(streamer, line, capacity);
    }
    return 0;
  }
  streamer->read_failures_in_row = 0;
  if (status == MPU9250_NOT_READY) {
    streamer->waiting_for_data = 1;
    if (time_reached(now_ms,
                     streamer->next_sample_ms + settings->data_ready_timeout_ms)) {
      declare_stopped(streamer, now_ms, "gives no new sample (ST1.DRDY stays clear)");
      return take_pending(streamer, line, capacity);
    }
    return 0;
  }

  streamer->waiting_for_data = 0;
  /* A sample was consumed: schedule the next on the 100 Hz grid, or re-phase when more
   * than a period behind (after a bring-up or a long stall). */
  streamer->next_sample_ms += settings->sample_period_ms;
  if (time_reached(now_ms, streamer->next_sample_ms)) {
    streamer->next_sample_ms = now_ms + settings->sample_period_ms;
  }
  if (reading.st1 & AK8963_ST1_DOR) ++streamer->counters.overruns;

  if (status == MPU9250_OVERFLOW) {
    ++streamer->counters.overflows;
    if (!time_reached(now_ms, streamer->next_overflow_report_ms) &&
        streamer->counters.overflows > 1) {
      return 0;
    }
    streamer->next_overflow_report_ms = now_ms + settings->retry_period_ms;
    Text text = message_begin(streamer,
                              "# warning: magnetic overflow (|x|+|y|+|z| >= 4912 uT), ");
    text_append_u32(&text, streamer->counters.overflows);
    text_append(&text, " samples dropped; move away from magnets");
    message_end(streamer, &text);
    return take_pending(streamer, line, capacity);
  }
  return format_sample(streamer, reading.field_uT, line, capacity);
}

size_t streamer_step(Streamer* streamer, uint32_t now_ms, char* line, size_t capacity) {
  if (streamer->held_length > 0) {
    /* The $MAG line of the $IMU line just sent: nothing may come between them. */
    const size_t length = streamer->held_length;
    streamer->held_length = 0;
    if (length + 1 > capacity) return 0;
    memcpy(line, streamer->held, length + 1);
    return length;
  }
  if (calibrating(streamer)) {
    CalrunSink sink = {queue_line, streamer};
    calrun_poll(streamer->calrun, now_ms, &sink);
  }
  if (streamer->pending_count > 0) return take_pending(streamer, line, capacity);
  if (!streamer->running) {
    if (!time_reached(now_ms, streamer->next_attempt_ms)) return 0;
    try_bring_up(streamer, now_ms);
    return take_pending(streamer, line, capacity);
  }
  return sample(streamer, now_ms, line, capacity);
}

static void report_status(Streamer* streamer) {
  const StreamerCounters* counters = &streamer->counters;
  Text text = message_begin(streamer, "# status: ");
  text_append(&text, streamer->running ? "streaming" : "sensor down");
  text_append(&text, streamer->settings.framed ? ", framed" : ", plain");
  text_append(&text, sends_inertial(streamer) ? " + imu" : "");
  text_append(&text, streamer->settings.calibrated ? ", calibrated" : ", raw");
  text_append(&text, "; samples ");
  text_append_u32(&text, counters->samples);
  text_append(&text, ", bring-ups ");
  text_append_u32(&text, counters->attempts);
  text_append(&text, ", bus recoveries ");
  text_append_u32(&text, counters->recoveries);
  message_end(streamer, &text);
  text = message_begin(streamer, "# dropped: overflows ");
  text_append_u32(&text, counters->overflows);
  text_append(&text, ", overruns ");
  text_append_u32(&text, counters->overruns);
  text_append(&text, ", read failures ");
  text_append_u32(&text, counters->read_failures);
  text_append(&text, ", unformattable ");
  text_append_u32(&text, counters->not_formatted);
  message_end(streamer, &text);
  if (streamer->calrun != NULL) {
    CalrunSink sink = {queue_line, streamer};
    if (calibrating(streamer)) {
      MagfitProgress progress;
      magfit_progress(&streamer->calrun->fit, &progress);
      text = message_begin(streamer, "# calibration run: ");
      text_append_u32(&text, progress.samples);
      text_append(&text, " samples, coverage ");
      text_append_u32(&text, progress.cells_covered * 100u / MAGFIT_COVERAGE_CELLS);
      text_append(&text, " %");
      message_end(streamer, &text);
    } else {
      calrun_describe(streamer->calrun, &sink);
    }
  }
}

/* s, e, z, g; returns 0 for any other command. */
static int calibration_command(Streamer* streamer, char command, uint32_t now_ms) {
  CalrunSink sink = {queue_line, streamer};
  switch (command) {
    case 's':
      if (!streamer->running) {
        queue_line(streamer, "# calibration run needs the sensor, which is down");
      } else {
        calrun_start(streamer->calrun, now_ms, &sink);
      }
      return 1;
    case 'e':
      calrun_stop(streamer->calrun, now_ms, &sink);
      return 1;
    case 'z':
      calrun_clear(streamer->calrun, &sink);
      if (active_calibration(streamer) == NULL) streamer->settings.calibrated = 0;
      return 1;
    case 'g':
      calrun_get(streamer->calrun, &sink);
      return 1;
    default:
      return 0;
  }
}

void streamer_command(Streamer* streamer, char command) {
  Text text;
  if (streamer->calrun != NULL &&
      calibration_command(streamer, command, streamer->last_poll_ms)) {
    return;
  }
  switch (command) {
    case 'c':
      if (active_calibration(streamer) == NULL) {
        text = message_begin(streamer, streamer->calrun != NULL
                                           ? "# no calibration: 's' starts a run"
                                           : "# no calibration compiled in");
      } else {
        streamer->settings.calibrated = !streamer->settings.calibrated;
        text = message_begin(streamer, !streamer->settings.calibrated
                                           ? "# calibrated output off: raw uT"
                                       : active_calibration(streamer)->aligned
                                           ? "# calibrated output on: h = R W (m - b)"
                                           : "# calibrated output on: h = W (m - b)");
      }
      break;
    case 'f':
      streamer->settings.framed = !streamer->settings.framed;
      text = message_begin(streamer, streamer->settings.framed
                                         ? "# framed lines: $MAG,seq,x,y,z*HH"
                                         : "# plain lines: x,y,z");
      break;
    case 'i':
      streamer->settings.inertial = !streamer->settings.inertial;
      text = message_begin(streamer,
                           !streamer->settings.inertial ? "# imu lines off: $MAG only"
                           : streamer->settings.framed
                               ? "# imu lines on: $IMU,seq,ax,ay,az,gx,gy,gz*HH "
                                 "before each $MAG"
                               : "# imu lines on with framed lines ('f')");
      break;
    case 'r':
      streamer->running = 0;
      streamer->next_attempt_ms = streamer->last_poll_ms;
      text = message_begin(streamer, "# restarting the sensor");
      break;
    case '?':
      report_status(streamer);
      return;
    case '\r':
    case '\n':
    case ' ':
      return;
    default:
      text = message_begin(streamer,
                           streamer->calrun != NULL
                               ? "# unknown command; c calibrate, f framed/plain, "
                                 "i imu, r restart, ? status, s/e calibration run, "
                                 "z clear, g get"
                               : "# unknown command; c calibrate, f framed/plain, "
                                 "i imu, r restart, ? status");
      break;
  }
  message_end(streamer, &text);
}

int streamer_led(const Streamer* streamer, uint32_t now_ms) {
  int on = 0;
  if (streamer->running && streamer->calrun != NULL &&
      calrun_led(streamer->calrun, now_ms, &on)) {
    return on;
  }
  if (streamer->running) return now_ms % 1000u < 50u;
  const uint32_t flashes = (uint32_t)streamer->error;
  if (flashes == 0) return 0; /* before the first attempt */
  /* flashes x (200 ms on, 300 ms off), then 1500 ms dark. */
  const uint32_t cycle_ms = flashes * 500u + 1500u;
  const uint32_t t = now_ms % cycle_ms;
  return t < flashes * 500u && t % 500u < 200u;
}
