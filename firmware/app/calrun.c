#include "calrun.h"

#include <math.h>
#include <string.h>

#include "text.h"

const CalrunSettings kDefaultCalrunSettings = {
    1000,                    /* progress_period_ms */
    2000,                    /* outcome_display_ms */
    &kDefaultMagfitSettings, /* fit */
};

/* Room for a line of MAGCAL_PROTOCOL_MAX_LINE characters, its "\r\n" and the NUL. */
#define LINE_CAPACITY (MAGCAL_PROTOCOL_MAX_LINE + 3)
/* A sensor axis within 20 degrees of a direction names it (the library's rule). */
#define NAMED_AXIS_COSINE 0.9397f

static int time_reached(uint32_t now_ms, uint32_t due_ms) {
  return (int32_t)(now_ms - due_ms) >= 0;
}

static void emit(CalrunSink* sink, const char* text) { sink->line(sink->context, text); }

/* Emits a $CAL line without its "\r\n" (the sink adds the terminator). */
static void emit_cal(CalrunSink* sink, const magcal_cal_line* line) {
  char text[LINE_CAPACITY];
  const size_t n = magcal_protocol_format_calibration(text, sizeof text, line);
  if (n < 2) {
    emit(sink, "# error: a calibration value cannot be written as a line");
    return;
  }
  text[n - 2] = '\0';
  emit(sink, text);
}

void calrun_init(Calrun* run, const CalrunSettings* settings, const CalstoreFlash* flash,
                 const CalstoreLayout* layout, const FirmwareCalibration* compiled) {
  memset(run, 0, sizeof *run);
  run->settings = *settings;
  run->flash = flash;
  run->layout = layout;
  run->compiled = compiled;
  run->load_status = calstore_load(flash, layout, &run->stored);
  if (run->load_status == CALSTORE_OK) {
    run->source = CALRUN_STORED;
    run->active = run->stored.calibration;
  } else if (compiled != NULL) {
    run->source = CALRUN_COMPILED;
    run->active = *compiled;
  }
}

const FirmwareCalibration* calrun_active(const Calrun* run) {
  return run->source == CALRUN_NONE ? NULL : &run->active;
}

/* "(record 3: 0.052 deg, coverage 97 %, 3000 samples)" */
static void append_record(Text* text, const CalstoreRecord* record) {
  text_append(text, "(record ");
  text_append_u32(text, record->sequence);
  text_append(text, ": ");
  text_append_number(text, record->predicted_heading_error_deg, 3);
  text_append(text, " deg, coverage ");
  text_append_u32(text, (uint32_t)(100.0f * record->coverage + 0.5f));
  text_append(text, " %, ");
  text_append_u32(text, record->samples);
  text_append(text, " samples)");
}

void calrun_describe(const Calrun* run, CalrunSink* sink) {
  char line[LINE_CAPACITY];
  Text text = {line, MAGCAL_PROTOCOL_MAX_LINE + 1, 0};
  line[0] = '\0';
  text_append(&text, "# calibration: ");
  switch (run->source) {
    case CALRUN_STORED:
      text_append(&text, "stored in flash ");
      append_record(&text, &run->stored);
      break;
    case CALRUN_UNSAVED:
      text_append(&text, "from the last run, not saved (lost at reset)");
      break;
    case CALRUN_COMPILED:
      text_append(&text, "compiled in");
      break;
    case CALRUN_NONE:
      text_append(&text, "none (flash: ");
      text_append(&text, calstore_status_name(run->load_status));
      text_append(&text, "); 's' starts a calibration run");
      break;
  }
  emit(sink, line);
}

void calrun_start(Calrun* run, uint32_t now_ms, CalrunSink* sink) {
  if (run->running) {
    emit(sink, "# calibration run already running: 'e' ends it and fits");
    return;
  }
  magfit_init(&run->fit, run->settings.fit);
  run->running = 1;
  run->outcome = 0;
  run->next_progress_ms = now_ms + run->settings.progress_period_ms;
  emit(sink,
       "# calibration run started: turn the device slowly through all orientations; "
       "'e' ends it and fits");
}

void calrun_add(Calrun* run, const float raw[3]) {
  if (run->running) magfit_add(&run->fit, raw);
}

void calrun_poll(Calrun* run, uint32_t now_ms, CalrunSink* sink) {
  if (!run->running || !time_reached(now_ms, run->next_progress_ms)) return;
  run->next_progress_ms += run->settings.progress_period_ms;
  if (time_reached(now_ms, run->next_progress_ms)) {
    run->next_progress_ms = now_ms + run->settings.progress_period_ms;
  }
  MagfitProgress progress;
  magfit_progress(&run->fit, &progress);
  magcal_cal_line line;
  memset(&line, 0, sizeof line);
  line.type = MAGCAL_CAL_PROGRESS;
  line.samples = progress.samples;
  line.cells_covered = progress.cells_covered;
  line.cells = MAGFIT_COVERAGE_CELLS;
  emit_cal(sink, &line);
}

static magcal_cal_status cal_status(MagfitStatus status) {
  switch (status) {
    case MAGFIT_OK:
      return MAGCAL_CAL_OK;
    case MAGFIT_TOO_FEW_SAMPLES:
      return MAGCAL_CAL_TOO_FEW_SAMPLES;
    case MAGFIT_DEGENERATE:
      return MAGCAL_CAL_DEGENERATE;
    case MAGFIT_NOT_ELLIPSOID:
      return MAGCAL_CAL_NOT_ELLIPSOID;
    case MAGFIT_ILL_CONDITIONED:
      return MAGCAL_CAL_ILL_CONDITIONED;
    case MAGFIT_HEADING_ERROR_TOO_LARGE:
      return MAGCAL_CAL_HEADING_ERROR_TOO_LARGE;
    case MAGFIT_NO_CONVERGENCE:
    case MAGFIT_INVALID_SETTINGS:
      break;
  }
  return MAGCAL_CAL_NO_CONVERGENCE;
}

/* The sensor axis (0, 1, 2) within 20 degrees of `direction`, or -1. */
static int named_axis(const float direction[3]) {
  for (int axis = 0; axis < 3; ++axis) {
    if (fabsf(direction[axis]) >= NAMED_AXIS_COSINE) return axis;
  }
  return -1;
}

/* What the user should do, in the library's words (coverage.h hints, simplest form). */
static void append_hint(Text* text, const MagfitResult* result) {
  static const char* const kAxes[] = {"X", "Y", "Z"};
  const int axis = named_axis(result->weak_axis);
  switch (result->hint) {
    case MAGFIT_HINT_UPSIDE_DOWN:
      if (axis == 2) {
        text_append(text,
                    "turn the device upside down (rotate 180 degrees about X or Y)");
      } else if (axis >= 0) {
        text_append(text, "point the sensor's ");
        text_append(text, kAxes[axis]);
        text_append(text, " axis the other way (rotate 180 degrees)");
      } else {
        text_append(text, "turn the device over (rotate 180 degrees)");
      }
      return;
    case MAGFIT_HINT_ROTATE_ABOUT:
      if (axis >= 0) {
        text_append(text, "rotate about the ");
        text_append(
            text,
            kAxes[(axis + 1) % 3 < (axis + 2) % 3 ? (axis + 1) % 3 : (axis + 2) % 3]);
        text_append(text, " and ");
        text_append(
            text,
            kAxes[(axis + 1) % 3 < (axis + 2) % 3 ? (axis + 2) % 3 : (axis + 1) % 3]);
        text_append(text, " axes");
      } else {
        text_append(text, "rotate about more axes");
      }
      return;
    case MAGFIT_HINT_MORE_ORIENTATIONS:
    case MAGFIT_HINT_NONE:
      break;
  }
  text_append(text, "turn the device through more orientations");
}

static void report_result(const MagfitResult* result, CalrunSink* sink) {
  char line[LINE_CAPACITY];
  Text text = {line, MAGCAL_PROTOCOL_MAX_LINE + 1, 0};
  line[0] = '\0';
  if (result->status == MAGFIT_OK) {
    text_append(&text, "# calibration accepted: predicted heading error ");
    text_append_number(&text, result->predicted_heading_error_deg, 3);
    text_append(&text, " deg RMS, coverage ");
  } else {
    text_append(&text, "# calibration refused, ");
    text_append(&text, magfit_status_name(result->status));
    text_append(&text, ": ");
    if (result->reason != MAGFIT_REASON_NONE &&
        result->reason != MAGFIT_REASON_COVERAGE &&
        result->reason != MAGFIT_REASON_CONDITION) {
      text_append(&text, magfit_reason_name(result->reason));
    } else {
      append_hint(&text, result);
    }
    text_append(&text, "; coverage ");
  }
  text_append_u32(&text, result->cells_covered * 100u / MAGFIT_COVERAGE_CELLS);
  text_append(&text, " %, ");
  text_append_u32(&text, result->samples);
  text_append(&text, " samples");
  emit(sink, line);
}

/* An alignment other than the identity (only a compiled-in header has one) as a message
 * after $CALW: "# alignment R: r00,r01,...,r22" (row-major, 6 decimals). A message, not a
 * $CAL line, so that every host of protocol 2 or later shows it and none counts it as
 * garbage; the calibrated output is R W (m - b). */
static void emit_alignment(const FirmwareCalibration* calibration, CalrunSink* sink) {
  if (!calibration->aligned) return;
  int identity = 1;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      if (calibration->alignment[i][j] != (i == j ? 1.0f : 0.0f)) identity = 0;
    }
  }
  if (identity) return;
  char line[LINE_CAPACITY];
  Text text = {line, MAGCAL_PROTOCOL_MAX_LINE + 1, 0};
  line[0] = '\0';
  text_append(&text, "# alignment R: ");
  for (int i = 0; i < 9; ++i) {
    if (i > 0) text_append(&text, ",");
    text_append_number(&text, calibration->alignment[i / 3][i % 3], 6);
  }
  emit(sink, line);
}

/* The $CALR line, and the calibration's $CALB and $CALW (and its alignment) when there
 * is one. */
static void emit_calibration(magcal_cal_origin origin, magcal_cal_status status,
                             uint32_t samples, uint32_t cells_covered, float heading_deg,
                             const FirmwareCalibration* calibration, CalrunSink* sink) {
  magcal_cal_line line;
  memset(&line, 0, sizeof line);
  line.type = MAGCAL_CAL_RESULT;
  line.origin = origin;
  line.status = status;
  line.samples = samples;
  line.cells_covered = cells_covered;
  line.cells = MAGFIT_COVERAGE_CELLS;
  line.heading_error_deg = heading_deg;
  emit_cal(sink, &line);
  if (status != MAGCAL_CAL_OK || calibration == NULL) return;
  line.type = MAGCAL_CAL_OFFSET;
  for (int i = 0; i < 3; ++i) line.values[i] = calibration->offset[i];
  line.values[3] = calibration->field_strength;
  emit_cal(sink, &line);
  line.type = MAGCAL_CAL_SOFT_IRON;
  const float(*w)[3] = calibration->soft_iron;
  const float upper[6] = {w[0][0], w[0][1], w[0][2], w[1][1], w[1][2], w[2][2]};
  memcpy(line.values, upper, sizeof upper);
  emit_cal(sink, &line);
  emit_alignment(calibration, sink);
}

static void save(Calrun* run, const MagfitResult* result, CalrunSink* sink) {
  char line[LINE_CAPACITY];
  Text text = {line, MAGCAL_PROTOCOL_MAX_LINE + 1, 0};
  line[0] = '\0';
  int flash_status = 0;
  const CalstoreStatus saved = calstore_save(
      run->flash, run->layout, &result->calibration, result->predicted_heading_error_deg,
      result->coverage, result->samples_used, &flash_status);
  run->active = result->calibration;
  if (saved == CALSTORE_OK &&
      calstore_load(run->flash, run->layout, &run->stored) == CALSTORE_OK) {
    run->source = CALRUN_STORED;
    run->load_status = CALSTORE_OK;
    text_append(&text, "# calibration saved to flash ");
    append_record(&text, &run->stored);
    text_append(&text, "; 'c' applies it");
  } else {
    run->source = CALRUN_UNSAVED;
    memset(&run->stored, 0, sizeof run->stored);
    run->stored.calibration = result->calibration;
    run->stored.predicted_heading_error_deg = result->predicted_heading_error_deg;
    run->stored.coverage = result->coverage;
    run->stored.samples = result->samples_used;
    text_append(&text, "# error: calibration not saved: ");
    text_append(&text, calstore_status_name(saved));
    if (saved == CALSTORE_FLASH_ERROR) {
      text_append(&text, " (IAP status ");
      text_append_u32(&text, (uint32_t)flash_status);
      text_append(&text, ")");
    }
    text_append(&text, "; it applies until reset");
  }
  emit(sink, line);
}

void calrun_stop(Calrun* run, uint32_t now_ms, CalrunSink* sink) {
  if (!run->running) {
    emit(sink, "# no calibration run: 's' starts one");
    return;
  }
  run->running = 0;
  MagfitResult result;
  magfit_solve(&run->fit, &result);
  report_result(&result, sink);
  emit_calibration(MAGCAL_CAL_FROM_RUN, cal_status(result.status), result.samples,
                   result.cells_covered, result.predicted_heading_error_deg,
                   &result.calibration, sink);
  run->outcome = result.status == MAGFIT_OK ? 1 : -1;
  run->outcome_until_ms = now_ms + run->settings.outcome_display_ms;
  if (result.status == MAGFIT_OK) save(run, &result, sink);
}

void calrun_clear(Calrun* run, CalrunSink* sink) {
  int flash_status = 0;
  const CalstoreStatus status = calstore_clear(run->flash, run->layout, &flash_status);
  char line[LINE_CAPACITY];
  Text text = {line, MAGCAL_PROTOCOL_MAX_LINE + 1, 0};
  line[0] = '\0';
  if (status != CALSTORE_OK) {
    text_append(&text, "# error: stored calibration not cleared: ");
    text_append(&text, calstore_status_name(status));
    text_append(&text, " (IAP status ");
    text_append_u32(&text, (uint32_t)flash_status);
    text_append(&text, ")");
    emit(sink, line);
    return;
  }
  run->load_status = CALSTORE_EMPTY;
  run->source = run->compiled != NULL ? CALRUN_COMPILED : CALRUN_NONE;
  if (run->compiled != NULL) run->active = *run->compiled;
  text_append(&text, "# stored calibration cleared; now applies: ");
  text_append(&text, run->compiled != NULL ? "the compiled-in one" : "none (raw output)");
  emit(sink, line);
}

void calrun_get(const Calrun* run, CalrunSink* sink) {
  switch (run->source) {
    case CALRUN_STORED:
    case CALRUN_UNSAVED:
      emit_calibration(
          run->source == CALRUN_STORED ? MAGCAL_CAL_FROM_FLASH : MAGCAL_CAL_FROM_RUN,
          MAGCAL_CAL_OK, run->stored.samples,
          (uint32_t)(run->stored.coverage * MAGFIT_COVERAGE_CELLS + 0.5f),
          run->stored.predicted_heading_error_deg, &run->active, sink);
      return;
    case CALRUN_COMPILED:
      emit_calibration(MAGCAL_CAL_COMPILED_IN, MAGCAL_CAL_OK, 0, 0, 0.0f, &run->active,
                       sink);
      return;
    case CALRUN_NONE:
      break;
  }
  emit_calibration(MAGCAL_CAL_FROM_FLASH, MAGCAL_CAL_NONE, 0, 0, 0.0f, NULL, sink);
}

int calrun_led(const Calrun* run, uint32_t now_ms, int* on) {
  if (run->running) {
    *on = now_ms % 250u < 125u; /* 4 Hz */
    return 1;
  }
  if (run->outcome != 0 && !time_reached(now_ms, run->outcome_until_ms)) {
    *on = run->outcome > 0 ? 1 : now_ms % 100u < 50u; /* steady, or 10 Hz flicker */
    return 1;
  }
  return 0;
}
