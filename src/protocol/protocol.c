/* The serial line protocol (include/magcal/protocol.h). C99, no heap, no libc calls:
 * the LPC1768 firmware compiles this file as it is. */
#include "magcal/protocol.h"

#include "protocol_internal.h"

/* ---- Small helpers ------------------------------------------------------------------
 */

static int is_space(char c) { return c == ' ' || c == '\t'; }
static int is_digit(char c) { return c >= '0' && c <= '9'; }

static int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  return -1;
}

static char lower(char c) { return (c >= 'A' && c <= 'Z') ? (char)(c - 'A' + 'a') : c; }

/* Case-insensitive equality of s[0, n) with the NUL-terminated lower-case word. */
static int equals_word(const char* s, size_t n, const char* word) {
  size_t i = 0;
  for (; i < n && word[i] != '\0'; ++i) {
    if (lower(s[i]) != word[i]) return 0;
  }
  return i == n && word[i] == '\0';
}

/* Exact powers of ten: every one up to 1e22 is representable in a double. */
static const double kPow10[] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,
                                1e8,  1e9,  1e10, 1e11, 1e12, 1e13, 1e14, 1e15,
                                1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};
/* Exact in float up to 1e10. */
static const float kPow10f[] = {1e0f, 1e1f, 1e2f, 1e3f, 1e4f, 1e5f,
                                1e6f, 1e7f, 1e8f, 1e9f, 1e10f};

/* Parses a whole decimal number s[0, n): [+-] digits [. digits] [(e|E) [+-] digits],
 * with at least one mantissa digit. "nan", "inf" and "infinity" (any case, signed) are
 * NUMBER_BAD_VALUE, as is a magnitude above MAGCAL_PROTOCOL_MAX_VALUE. */
magcal_number_result magcal_internal_parse_number(const char* s, size_t n, float* out) {
  size_t i = 0;
  int negative = 0;
  uint64_t mantissa = 0;
  int significant = 0; /* digits held in mantissa (at most 19) */
  int exponent10 = 0;  /* value = mantissa * 10^exponent10 */
  int digits = 0;      /* mantissa digits seen, significant or not */
  double value;

  if (i < n && (s[i] == '+' || s[i] == '-')) {
    negative = s[i] == '-';
    ++i;
  }
  if (equals_word(s + i, n - i, "nan") || equals_word(s + i, n - i, "inf") ||
      equals_word(s + i, n - i, "infinity")) {
    return NUMBER_BAD_VALUE;
  }
  for (; i < n && is_digit(s[i]); ++i) {
    ++digits;
    if (mantissa == 0 && s[i] == '0') continue; /* leading zeros carry nothing */
    if (significant < 19) {
      mantissa = mantissa * 10u + (uint64_t)(s[i] - '0');
      ++significant;
    } else {
      ++exponent10; /* digits beyond 19 only scale */
    }
  }
  if (i < n && s[i] == '.') {
    ++i;
    for (; i < n && is_digit(s[i]); ++i) {
      ++digits;
      if (mantissa == 0 && s[i] == '0') {
        --exponent10;
        continue;
      }
      if (significant < 19) {
        mantissa = mantissa * 10u + (uint64_t)(s[i] - '0');
        ++significant;
        --exponent10;
      }
    }
  }
  if (digits == 0) return NUMBER_SYNTAX;
  if (i < n && (s[i] == 'e' || s[i] == 'E')) {
    int exponent_negative = 0;
    int exponent = 0;
    int exponent_digits = 0;
    ++i;
    if (i < n && (s[i] == '+' || s[i] == '-')) {
      exponent_negative = s[i] == '-';
      ++i;
    }
    for (; i < n && is_digit(s[i]); ++i) {
      ++exponent_digits;
      if (exponent < 10000) exponent = exponent * 10 + (s[i] - '0'); /* saturate */
    }
    if (exponent_digits == 0) return NUMBER_SYNTAX;
    exponent10 += exponent_negative ? -exponent : exponent;
  }
  if (i != n) return NUMBER_SYNTAX;

  if (mantissa == 0) {
    *out = 0.0f;
    return NUMBER_OK;
  }
  /* The magnitude is below 10^(significant + exponent10); above 10^7 it exceeds 1e6. */
  if (significant + exponent10 > 7) return NUMBER_BAD_VALUE;
  if (mantissa < (1u << 24) && exponent10 >= -10 && exponent10 <= 0) {
    /* Both operands exact in float: one correctly rounded division. */
    value = (double)((float)mantissa / kPow10f[-exponent10]);
  } else if (mantissa < ((uint64_t)1 << 53) && exponent10 >= -22 && exponent10 <= 0) {
    value = (double)mantissa / kPow10[-exponent10];
  } else if (exponent10 > 0) {
    value = (double)mantissa * kPow10[exponent10]; /* exponent10 <= 7 here */
  } else {
    /* Very small or very long: within a few double ulps, far below float resolution. */
    value = (double)mantissa;
    while (exponent10 < -22) {
      value /= 1e22;
      exponent10 += 22;
    }
    value /= kPow10[-exponent10];
  }
  if (value > (double)MAGCAL_PROTOCOL_MAX_VALUE) return NUMBER_BAD_VALUE;
  *out = negative ? -(float)value : (float)value;
  return NUMBER_OK;
}

/* True when s[0, n) is a prefix of some number (possibly empty), e.g. "", "-", "1.",
 * "1e", "1e-". */
int magcal_internal_is_number_prefix(const char* s, size_t n) {
  size_t i = 0;
  int digits = 0;
  if (i < n && (s[i] == '+' || s[i] == '-')) ++i;
  for (; i < n && is_digit(s[i]); ++i) ++digits;
  if (i < n && s[i] == '.') {
    ++i;
    for (; i < n && is_digit(s[i]); ++i) ++digits;
  }
  if (i < n && (s[i] == 'e' || s[i] == 'E')) {
    if (digits == 0) return 0;
    ++i;
    if (i < n && (s[i] == '+' || s[i] == '-')) ++i;
    for (; i < n && is_digit(s[i]); ++i) {
    }
  }
  return i == n;
}

/* Trims spaces and tabs from both ends of [*begin, *end). */
static void trim(const char** begin, const char** end) {
  while (*begin < *end && is_space(**begin)) ++*begin;
  while (*end > *begin && is_space(*(*end - 1))) --*end;
}

/* Parses "x,y,z" from [s, end), values optionally surrounded by whitespace when
 * allow_space. Returns SAMPLE, BAD_VALUE, PARTIAL (a proper prefix) or BAD_SYNTAX. */
static magcal_line_kind parse_triple(const char* s, const char* end, int allow_space,
                                     float values[3]) {
  int field = 0;
  int bad_value = 0;
  const char* begin = s;
  for (;;) {
    const char* stop = begin;
    const char* value_begin;
    const char* value_end;
    magcal_number_result result;
    while (stop < end && *stop != ',') ++stop;
    value_begin = begin;
    value_end = stop;
    if (allow_space) trim(&value_begin, &value_end);
    if (stop == end && field < 2) {
      /* The line ended before three fields: partial if it is a valid prefix. */
      if (magcal_internal_is_number_prefix(value_begin,
                                           (size_t)(value_end - value_begin))) {
        return bad_value ? MAGCAL_LINE_BAD_VALUE : MAGCAL_LINE_PARTIAL;
      }
      return MAGCAL_LINE_BAD_SYNTAX;
    }
    if (field == 2 && stop != end) return MAGCAL_LINE_BAD_SYNTAX; /* a fourth field */
    result = magcal_internal_parse_number(value_begin, (size_t)(value_end - value_begin),
                                          &values[field]);
    if (result == NUMBER_SYNTAX) {
      if (field == 2 && magcal_internal_is_number_prefix(
                            value_begin, (size_t)(value_end - value_begin))) {
        return MAGCAL_LINE_PARTIAL; /* e.g. "1,2,-" or "1,2,3e" */
      }
      return MAGCAL_LINE_BAD_SYNTAX;
    }
    if (result == NUMBER_BAD_VALUE) bad_value = 1;
    if (field == 2) return bad_value ? MAGCAL_LINE_BAD_VALUE : MAGCAL_LINE_SAMPLE;
    ++field;
    begin = stop + 1;
  }
}

int magcal_internal_parse_u32(const char* s, const char* end, uint32_t* seq) {
  uint64_t value = 0;
  if (s == end || end - s > 10) return 0;
  for (; s < end; ++s) {
    if (!is_digit(*s)) return 0;
    value = value * 10u + (uint64_t)(*s - '0');
  }
  if (value > 0xFFFFFFFFu) return 0;
  *seq = (uint32_t)value;
  return 1;
}

/* True when body [s, end) (after '$', before any '*') is a prefix of "MAG,<seq>,x,y,z",
 * or with `whole` that body itself. */
static int is_frame_body_prefix(const char* s, const char* end, int whole) {
  static const char kTag[] = "MAG,";
  const char* p = s;
  const char* stop;
  float values[3];
  size_t i;
  for (i = 0; i < 4; ++i, ++p) {
    if (p == end) return !whole;
    if (*p != kTag[i]) return 0;
  }
  stop = p;
  while (stop < end && is_digit(*stop)) ++stop;
  if (stop - p > 10) return 0;
  if (stop == end) return !whole;
  if (*stop != ',' || stop == p) return 0;
  {
    const magcal_line_kind kind = parse_triple(stop + 1, end, 0, values);
    return (kind == MAGCAL_LINE_PARTIAL && !whole) || kind == MAGCAL_LINE_SAMPLE ||
           kind == MAGCAL_LINE_BAD_VALUE;
  }
}

static magcal_line_kind parse_framed(const char* s, const char* end,
                                     magcal_sample* sample) {
  /* s points at '$'. */
  const char* body = s + 1;
  const char* star = body;
  const char* p;
  const char* seq_end;
  uint32_t seq = 0;
  float values[3];
  magcal_line_kind kind;
  int high, low;

  while (star < end && *star != '*') ++star;
  if (star == end) {
    return is_frame_body_prefix(body, end, 0) ||
                   magcal_internal_is_calibration_prefix(body, end) ||
                   magcal_internal_is_inertial_prefix(body, end)
               ? MAGCAL_LINE_PARTIAL
               : MAGCAL_LINE_BAD_SYNTAX;
  }
  p = star + 1;
  if (end - p < 2) {
    /* "*" or "*H": partial when what precedes is a whole frame body. */
    if ((p == end || hex_value(*p) >= 0) &&
        (is_frame_body_prefix(body, star, 1) ||
         magcal_internal_parse_calibration_body(body, star, NULL) ==
             MAGCAL_LINE_CALIBRATION ||
         magcal_internal_parse_inertial_body(body, star, NULL) == MAGCAL_LINE_INERTIAL)) {
      return MAGCAL_LINE_PARTIAL;
    }
    return MAGCAL_LINE_BAD_SYNTAX;
  }
  high = hex_value(p[0]);
  low = hex_value(p[1]);
  if (high < 0 || low < 0) return MAGCAL_LINE_BAD_SYNTAX;
  for (p += 2; p < end; ++p) {
    if (!is_space(*p)) return MAGCAL_LINE_BAD_SYNTAX;
  }
  if (magcal_protocol_checksum(body, (size_t)(star - body)) !=
      (uint8_t)(high * 16 + low)) {
    return MAGCAL_LINE_BAD_CHECKSUM;
  }
  if (star - body >= 3 && body[0] == 'C' && body[1] == 'A' && body[2] == 'L') {
    return magcal_internal_parse_calibration_body(body, star, NULL);
  }
  if (star - body >= 3 && body[0] == 'I' && body[1] == 'M' && body[2] == 'U') {
    return magcal_internal_parse_inertial_body(body, star, NULL);
  }
  if (star - body < 4 || body[0] != 'M' || body[1] != 'A' || body[2] != 'G' ||
      body[3] != ',') {
    return MAGCAL_LINE_BAD_SYNTAX;
  }
  p = body + 4;
  seq_end = p;
  while (seq_end < star && *seq_end != ',') ++seq_end;
  if (seq_end == star || !magcal_internal_parse_u32(p, seq_end, &seq))
    return MAGCAL_LINE_BAD_SYNTAX;
  kind = parse_triple(seq_end + 1, star, 0, values);
  /* The checksum matched, so a short body was sent that way: garbage, not partial. */
  if (kind == MAGCAL_LINE_PARTIAL) return MAGCAL_LINE_BAD_SYNTAX;
  if (kind == MAGCAL_LINE_SAMPLE && sample != NULL) {
    sample->x = values[0];
    sample->y = values[1];
    sample->z = values[2];
    sample->seq = seq;
    sample->has_seq = 1;
  }
  return kind;
}

/* ---- Public API ---------------------------------------------------------------------
 */

magcal_line_kind magcal_protocol_parse(const char* line, size_t length,
                                       magcal_sample* sample) {
  const char* begin = line;
  const char* end = line + length;
  if (length > 0 && line[length - 1] == '\r') --end;
  if ((size_t)(end - begin) > MAGCAL_PROTOCOL_MAX_LINE) return MAGCAL_LINE_TOO_LONG;
  while (begin < end && is_space(*begin)) ++begin;
  if (begin == end) return MAGCAL_LINE_EMPTY;
  if (*begin == '#') return MAGCAL_LINE_MESSAGE;
  if (*begin == '$') return parse_framed(begin, end, sample);
  {
    float values[3];
    const magcal_line_kind kind = parse_triple(begin, end, 1, values);
    if (kind == MAGCAL_LINE_SAMPLE && sample != NULL) {
      sample->x = values[0];
      sample->y = values[1];
      sample->z = values[2];
      sample->seq = 0;
      sample->has_seq = 0;
    }
    return kind;
  }
}

uint8_t magcal_protocol_checksum(const char* bytes, size_t length) {
  uint8_t sum = 0;
  size_t i;
  for (i = 0; i < length; ++i) sum ^= (uint8_t)bytes[i];
  return sum;
}

size_t magcal_internal_format_fixed(char* p, float value, int decimals) {
  static const float kScale[] = {1e0f, 1e1f, 1e2f, 1e3f, 1e4f, 1e5f, 1e6f};
  const float scaled = value * kScale[decimals];
  uint32_t units;
  char digits[10];
  size_t count = 0;
  size_t n = 0;
  /* Also false for NaN. */
  if (!(value <= MAGCAL_PROTOCOL_MAX_VALUE && value >= -MAGCAL_PROTOCOL_MAX_VALUE)) {
    return 0;
  }
  {
    /* Round half away from zero without adding 0.5f, which itself rounds (to even)
     * above 2^23. magnitude - truncated is exact: both are floats within a factor 2,
     * or truncated is 0. */
    const float magnitude = scaled < 0.0f ? -scaled : scaled;
    if (!(magnitude < 4294967040.0f)) return 0; /* the largest float below 2^32 */
    units = (uint32_t)magnitude;
    if (magnitude - (float)units >= 0.5f) {
      if (units == 0xFFFFFFFFu) return 0;
      ++units;
    }
    if (scaled < 0.0f && units != 0) p[n++] = '-';
  }
  /* At least decimals + 1 digits, so that 5 hundredths reads "0.05". */
  do {
    digits[count++] = (char)('0' + units % 10u);
    units /= 10u;
  } while (units != 0 || count < (size_t)decimals + 1);
  while (count > (size_t)decimals) p[n++] = digits[--count];
  if (decimals > 0) {
    p[n++] = '.';
    while (count > 0) p[n++] = digits[--count];
  }
  return n;
}

void magcal_internal_frame_body(const char* line, const char** body, const char** end) {
  const char* p = line;
  while (*p != '$') ++p; /* parse found it: only blanks before it */
  *body = p + 1;
  while (*p != '*') ++p;
  *end = p;
}

size_t magcal_internal_put(char* p, const char* text) {
  size_t n = 0;
  for (; text[n] != '\0'; ++n) p[n] = text[n];
  return n;
}

size_t magcal_internal_format_u32(char* p, uint32_t seq) {
  char digits[10];
  size_t count = 0;
  size_t n = 0;
  do {
    digits[count++] = (char)('0' + seq % 10u);
    seq /= 10u;
  } while (seq != 0);
  while (count > 0) p[n++] = digits[--count];
  return n;
}

static size_t format_triple(char* p, float x, float y, float z) {
  const float values[3] = {x, y, z};
  size_t n = 0;
  int i;
  for (i = 0; i < 3; ++i) {
    const size_t written = magcal_internal_format_fixed(p + n, values[i], 2);
    if (written == 0) return 0;
    n += written;
    if (i < 2) p[n++] = ',';
  }
  return n;
}

static size_t copy_out(char* buffer, size_t capacity, const char* line, size_t length) {
  size_t i;
  if (length == 0 || buffer == NULL || length + 1 > capacity) return 0;
  for (i = 0; i < length; ++i) buffer[i] = line[i];
  buffer[length] = '\0';
  return length;
}

size_t magcal_protocol_format_plain(char* buffer, size_t capacity, float x, float y,
                                    float z) {
  char line[MAGCAL_PROTOCOL_MAX_FORMATTED + 1];
  size_t n = format_triple(line, x, y, z);
  if (n == 0) return 0;
  line[n++] = '\r';
  line[n++] = '\n';
  return copy_out(buffer, capacity, line, n);
}

size_t magcal_protocol_format_framed(char* buffer, size_t capacity, uint32_t seq, float x,
                                     float y, float z) {
  char line[MAGCAL_PROTOCOL_MAX_FORMATTED + 1];
  size_t n = magcal_internal_put(line, "$MAG,");
  size_t written;
  n += magcal_internal_format_u32(line + n, seq);
  line[n++] = ',';
  written = format_triple(line + n, x, y, z);
  if (written == 0) return 0;
  n += written;
  return magcal_internal_finish_frame(line, n, buffer, capacity);
}

size_t magcal_internal_finish_frame(char* line, size_t n, char* buffer, size_t capacity) {
  static const char kHex[] = "0123456789ABCDEF";
  const uint8_t sum = magcal_protocol_checksum(line + 1, n - 1);
  line[n++] = '*';
  line[n++] = kHex[sum >> 4];
  line[n++] = kHex[sum & 0x0F];
  line[n++] = '\r';
  line[n++] = '\n';
  return copy_out(buffer, capacity, line, n);
}

const char* magcal_line_kind_name(magcal_line_kind kind) {
  switch (kind) {
    case MAGCAL_LINE_SAMPLE:
      return "sample";
    case MAGCAL_LINE_MESSAGE:
      return "message";
    case MAGCAL_LINE_EMPTY:
      return "empty";
    case MAGCAL_LINE_BAD_SYNTAX:
      return "garbage";
    case MAGCAL_LINE_BAD_CHECKSUM:
      return "bad checksum";
    case MAGCAL_LINE_BAD_VALUE:
      return "bad value";
    case MAGCAL_LINE_TOO_LONG:
      return "too long";
    case MAGCAL_LINE_PARTIAL:
      return "partial";
    case MAGCAL_LINE_CALIBRATION:
      return "calibration";
    case MAGCAL_LINE_INERTIAL:
      return "inertial";
  }
  return "unknown";
}
