/* The on-device calibration lines of protocol 2 (include/magcal/protocol.h): $CALP
 * progress, $CALR result, $CALB offset and field, $CALW soft iron. C99, no heap, no libc
 * calls, as protocol.c. */
#include "magcal/protocol.h"
#include "protocol_internal.h"

/* Decimals written: 0.001 of a uT for b and the field (a hundredth of the AK8963's noise)
 * and 1e-6 for W (float resolution of entries near 1); 0.001 degree of heading error. */
#define OFFSET_DECIMALS 3
#define SOFT_IRON_DECIMALS 6
#define HEADING_DECIMALS 3

static const char* const kOrigins[] = {"run", "stored", "compiled"};
static const char* const kStatuses[] = {"ok",
                                        "none",
                                        "too-few-samples",
                                        "degenerate",
                                        "not-ellipsoid",
                                        "no-convergence",
                                        "ill-conditioned",
                                        "heading-error-too-large"};
#define ORIGINS ((int)(sizeof kOrigins / sizeof kOrigins[0]))
#define STATUSES ((int)(sizeof kStatuses / sizeof kStatuses[0]))

/* The tag letter after "CAL" and the number of fields after it. */
static const char kTags[] = "PRBW";
static const int kFields[] = {3, 6, 4, 6};

const char* magcal_cal_status_name(magcal_cal_status status) {
  return (unsigned)status < (unsigned)STATUSES ? kStatuses[status] : "unknown";
}

const char* magcal_cal_origin_name(magcal_cal_origin origin) {
  return (unsigned)origin < (unsigned)ORIGINS ? kOrigins[origin] : "unknown";
}

/* Index of the word [s, end) in words[0, count), or -1. Exact, lower case. */
static int find_word(const char* s, const char* end, const char* const* words,
                     int count) {
  int w;
  for (w = 0; w < count; ++w) {
    const char* p = s;
    const char* q = words[w];
    while (p < end && *q != '\0' && *p == *q) {
      ++p;
      ++q;
    }
    if (p == end && *q == '\0') return w;
  }
  return -1;
}

/* Splits [s, end) at commas into at most `max` fields; returns how many, or max + 1
 * when there are more. */
static int split(const char* s, const char* end, const char** begins, const char** ends,
                 int max) {
  int count = 0;
  for (;;) {
    const char* stop = s;
    while (stop < end && *stop != ',') ++stop;
    if (count == max) return max + 1;
    begins[count] = s;
    ends[count] = stop;
    ++count;
    if (stop == end) return count;
    s = stop + 1;
  }
}

magcal_line_kind magcal_internal_parse_calibration_body(const char* body, const char* end,
                                                        magcal_cal_line* out) {
  const char* begins[6];
  const char* ends[6];
  magcal_cal_line line;
  int type = -1;
  int i, bad_value = 0;
  if (end - body < 5 || body[0] != 'C' || body[1] != 'A' || body[2] != 'L' ||
      body[4] != ',') {
    return MAGCAL_LINE_BAD_SYNTAX;
  }
  for (i = 0; i < 4; ++i) {
    if (body[3] == kTags[i]) type = i;
  }
  if (type < 0 || split(body + 5, end, begins, ends, 6) != kFields[type]) {
    return MAGCAL_LINE_BAD_SYNTAX;
  }
  line.type = (magcal_cal_type)type;
  line.samples = line.cells_covered = line.cells = 0;
  line.origin = MAGCAL_CAL_FROM_RUN;
  line.status = MAGCAL_CAL_OK;
  line.heading_error_deg = 0.0f;
  for (i = 0; i < 6; ++i) line.values[i] = 0.0f;
  switch (line.type) {
    case MAGCAL_CAL_PROGRESS:
    case MAGCAL_CAL_RESULT: {
      const int first = line.type == MAGCAL_CAL_RESULT ? 2 : 0;
      if (line.type == MAGCAL_CAL_RESULT) {
        const int origin = find_word(begins[0], ends[0], kOrigins, ORIGINS);
        const int status = find_word(begins[1], ends[1], kStatuses, STATUSES);
        if (origin < 0 || status < 0) return MAGCAL_LINE_BAD_SYNTAX;
        line.origin = (magcal_cal_origin)origin;
        line.status = (magcal_cal_status)status;
      }
      if (!magcal_internal_parse_u32(begins[first], ends[first], &line.samples) ||
          !magcal_internal_parse_u32(begins[first + 1], ends[first + 1],
                                     &line.cells_covered) ||
          !magcal_internal_parse_u32(begins[first + 2], ends[first + 2], &line.cells)) {
        return MAGCAL_LINE_BAD_SYNTAX;
      }
      if (line.cells_covered > line.cells) bad_value = 1;
      if (line.type == MAGCAL_CAL_RESULT) {
        const magcal_number_result result = magcal_internal_parse_number(
            begins[5], (size_t)(ends[5] - begins[5]), &line.heading_error_deg);
        if (result == NUMBER_SYNTAX) return MAGCAL_LINE_BAD_SYNTAX;
        if (result == NUMBER_BAD_VALUE || line.heading_error_deg < 0.0f) bad_value = 1;
      }
      break;
    }
    case MAGCAL_CAL_OFFSET:
    case MAGCAL_CAL_SOFT_IRON:
      for (i = 0; i < kFields[type]; ++i) {
        const magcal_number_result result = magcal_internal_parse_number(
            begins[i], (size_t)(ends[i] - begins[i]), &line.values[i]);
        if (result == NUMBER_SYNTAX) return MAGCAL_LINE_BAD_SYNTAX;
        if (result == NUMBER_BAD_VALUE) bad_value = 1;
      }
      if (line.type == MAGCAL_CAL_OFFSET && !(line.values[3] > 0.0f)) bad_value = 1;
      break;
  }
  if (bad_value) return MAGCAL_LINE_BAD_VALUE;
  if (out != 0) *out = line;
  return MAGCAL_LINE_CALIBRATION;
}

int magcal_internal_is_calibration_prefix(const char* body, const char* end) {
  static const char kStart[] = "CAL";
  const char* p = body;
  int i;
  for (i = 0; i < 3; ++i, ++p) {
    if (p == end) return 1;
    if (*p != kStart[i]) return 0;
  }
  if (p == end) return 1;
  if (*p != 'P' && *p != 'R' && *p != 'B' && *p != 'W') return 0;
  if (++p == end) return 1;
  if (*p != ',') return 0;
  /* The fields: numbers, words of lower-case letters and '-', commas. */
  for (++p; p < end; ++p) {
    const char c = *p;
    if (!((c >= '0' && c <= '9') || (c >= 'a' && c <= 'z') || c == '-' || c == '+' ||
          c == '.' || c == ',' || c == 'E')) {
      return 0;
    }
  }
  return 1;
}

magcal_line_kind magcal_protocol_parse_calibration(const char* line, size_t length,
                                                   magcal_cal_line* out) {
  const magcal_line_kind kind = magcal_protocol_parse(line, length, 0);
  const char* body;
  const char* end;
  if (kind != MAGCAL_LINE_CALIBRATION || out == 0) return kind;
  magcal_internal_frame_body(line, &body, &end);
  return magcal_internal_parse_calibration_body(body, end, out);
}

/* Appends a uint32 and a comma. */
static size_t put_u32(char* p, uint32_t value) {
  const size_t n = magcal_internal_format_u32(p, value);
  p[n] = ',';
  return n + 1;
}

static size_t put_word(char* p, const char* word) {
  const size_t n = magcal_internal_put(p, word);
  p[n] = ',';
  return n + 1;
}

size_t magcal_protocol_format_calibration(char* buffer, size_t capacity,
                                          const magcal_cal_line* line) {
  /* The longest: "$CALW," + 6 x "-4294.967295" + 5 commas = 83, plus "*HH\r\n". */
  char text[MAGCAL_PROTOCOL_MAX_LINE + 8];
  size_t n = 0;
  int i, count, decimals;
  if ((unsigned)line->type > 3u) return 0; /* enums may be unsigned (short) */
  n += magcal_internal_put(text, "$CAL");
  text[n++] = kTags[line->type];
  text[n++] = ',';
  switch (line->type) {
    case MAGCAL_CAL_RESULT:
      if ((unsigned)line->origin >= (unsigned)ORIGINS ||
          (unsigned)line->status >= (unsigned)STATUSES) {
        return 0;
      }
      n += put_word(text + n, kOrigins[line->origin]);
      n += put_word(text + n, kStatuses[line->status]);
      /* The counts follow, as in a progress line. */
      /* fall through */
    case MAGCAL_CAL_PROGRESS:
      n += put_u32(text + n, line->samples);
      n += put_u32(text + n, line->cells_covered);
      n += magcal_internal_format_u32(text + n, line->cells);
      if (line->type == MAGCAL_CAL_RESULT) {
        size_t written;
        text[n++] = ',';
        written = magcal_internal_format_fixed(text + n, line->heading_error_deg,
                                               HEADING_DECIMALS);
        if (written == 0) return 0;
        n += written;
      }
      break;
    case MAGCAL_CAL_OFFSET:
    case MAGCAL_CAL_SOFT_IRON:
      count = line->type == MAGCAL_CAL_OFFSET ? 4 : 6;
      decimals = line->type == MAGCAL_CAL_OFFSET ? OFFSET_DECIMALS : SOFT_IRON_DECIMALS;
      for (i = 0; i < count; ++i) {
        const size_t written =
            magcal_internal_format_fixed(text + n, line->values[i], decimals);
        if (written == 0) return 0;
        n += written;
        if (i + 1 < count) text[n++] = ',';
      }
      break;
  }
  return magcal_internal_finish_frame(text, n, buffer, capacity);
}

size_t magcal_protocol_format_number(char* buffer, size_t capacity, float value,
                                     int decimals) {
  char text[24];
  size_t n, i;
  if (decimals < 0 || decimals > 6) return 0;
  n = magcal_internal_format_fixed(text, value, decimals);
  if (n == 0 || n + 1 > capacity) return 0;
  for (i = 0; i < n; ++i) buffer[i] = text[i];
  buffer[n] = '\0';
  return n;
}
