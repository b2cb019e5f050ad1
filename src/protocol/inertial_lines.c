/* The $IMU line of protocol 3 (include/magcal/protocol.h): the accelerometer and the
 * gyroscope of a framed sample. C99, no heap, no libc calls, as protocol.c. */
#include "magcal/protocol.h"
#include "protocol_internal.h"

/* 0.001 m/s^2 (0.1 mg, below an MPU-9250's noise) and 0.0001 rad/s (0.006 deg/s). */
#define ACCEL_DECIMALS 3
#define GYRO_DECIMALS 4
#define VALUES 6

static int in_range(float value, float limit) {
  return value <= limit && value >= -limit;
}

static float limit_of(int i) {
  return i < 3 ? MAGCAL_PROTOCOL_MAX_ACCEL : MAGCAL_PROTOCOL_MAX_GYRO;
}

magcal_line_kind magcal_internal_parse_inertial_body(const char* body, const char* end,
                                                     magcal_inertial* out) {
  magcal_inertial inertial;
  const char* p;
  const char* stop;
  int i, bad_value = 0;
  if (end - body < 4 || body[0] != 'I' || body[1] != 'M' || body[2] != 'U' ||
      body[3] != ',') {
    return MAGCAL_LINE_BAD_SYNTAX;
  }
  p = body + 4;
  stop = p;
  while (stop < end && *stop != ',') ++stop;
  if (stop == end || !magcal_internal_parse_u32(p, stop, &inertial.seq)) {
    return MAGCAL_LINE_BAD_SYNTAX;
  }
  for (i = 0; i < VALUES; ++i) {
    float* value = i < 3 ? &inertial.accel[i] : &inertial.gyro[i - 3];
    magcal_number_result result;
    if (stop == end) return MAGCAL_LINE_BAD_SYNTAX; /* fewer than six values */
    p = stop + 1;
    stop = p;
    while (stop < end && *stop != ',') ++stop;
    result = magcal_internal_parse_number(p, (size_t)(stop - p), value);
    if (result == NUMBER_SYNTAX) return MAGCAL_LINE_BAD_SYNTAX;
    if (result == NUMBER_BAD_VALUE || !in_range(*value, limit_of(i))) bad_value = 1;
  }
  if (stop != end) return MAGCAL_LINE_BAD_SYNTAX; /* a seventh value */
  if (bad_value) return MAGCAL_LINE_BAD_VALUE;
  if (out != 0) *out = inertial;
  return MAGCAL_LINE_INERTIAL;
}

int magcal_internal_is_inertial_prefix(const char* body, const char* end) {
  static const char kTag[] = "IMU,";
  const char* p = body;
  const char* stop;
  int i, fields;
  for (i = 0; i < 4; ++i, ++p) {
    if (p == end) return 1;
    if (*p != kTag[i]) return 0;
  }
  stop = p;
  while (stop < end && *stop >= '0' && *stop <= '9') ++stop;
  if (stop - p > 10) return 0;
  if (stop == end) return 1;
  if (*stop != ',' || stop == p) return 0;
  for (fields = 0; fields < VALUES; ++fields) {
    p = stop + 1;
    stop = p;
    while (stop < end && *stop != ',') ++stop;
    if (!magcal_internal_is_number_prefix(p, (size_t)(stop - p))) return 0;
    if (stop == end) return 1;
  }
  return 0; /* a seventh value */
}

magcal_line_kind magcal_protocol_parse_inertial(const char* line, size_t length,
                                                magcal_inertial* out) {
  const magcal_line_kind kind = magcal_protocol_parse(line, length, 0);
  const char* body;
  const char* end;
  if (kind != MAGCAL_LINE_INERTIAL || out == 0) return kind;
  magcal_internal_frame_body(line, &body, &end);
  return magcal_internal_parse_inertial_body(body, end, out);
}

size_t magcal_protocol_format_inertial(char* buffer, size_t capacity,
                                       const magcal_inertial* inertial) {
  char text[MAGCAL_PROTOCOL_MAX_INERTIAL_FORMATTED + 1];
  size_t n = magcal_internal_put(text, "$IMU,");
  int i;
  n += magcal_internal_format_u32(text + n, inertial->seq);
  for (i = 0; i < VALUES; ++i) {
    const float value = i < 3 ? inertial->accel[i] : inertial->gyro[i - 3];
    size_t written;
    if (!in_range(value, limit_of(i))) return 0; /* also NaN */
    text[n++] = ',';
    written = magcal_internal_format_fixed(text + n, value,
                                           i < 3 ? ACCEL_DECIMALS : GYRO_DECIMALS);
    if (written == 0) return 0;
    n += written;
  }
  return magcal_internal_finish_frame(text, n, buffer, capacity);
}
