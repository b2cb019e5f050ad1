/* Shared by protocol.c (samples, messages), calibration_lines.c (the $CAL lines of
 * protocol 2) and inertial_lines.c (the $IMU line of protocol 3): number parsing and
 * formatting, and the frame tail. Not installed. */
#ifndef MAGCAL_SRC_PROTOCOL_PROTOCOL_INTERNAL_H_
#define MAGCAL_SRC_PROTOCOL_PROTOCOL_INTERNAL_H_

#include "magcal/protocol.h"

typedef enum { NUMBER_OK, NUMBER_SYNTAX, NUMBER_BAD_VALUE } magcal_number_result;

/* A whole decimal number s[0, n) (protocol.h's grammar); NUMBER_BAD_VALUE for nan, inf
 * and magnitudes above MAGCAL_PROTOCOL_MAX_VALUE. */
magcal_number_result magcal_internal_parse_number(const char* s, size_t n, float* out);
/* True when s[0, n) is a prefix of some number (possibly empty), e.g. "", "-", "1.". */
int magcal_internal_is_number_prefix(const char* s, size_t n);
/* The decimal uint32 [s, end) (1 to 10 digits); 0 when it is not one. */
int magcal_internal_parse_u32(const char* s, const char* end, uint32_t* value);
/* Writes value with `decimals` (0..6) decimals, rounded half away from zero, at p;
 * returns the bytes written (at most 18), or 0 when the value is not finite, above
 * MAGCAL_PROTOCOL_MAX_VALUE, or its scaled magnitude does not fit 32 bits. */
size_t magcal_internal_format_fixed(char* p, float value, int decimals);
size_t magcal_internal_format_u32(char* p, uint32_t value);
/* Appends "*HH\r\n" to the frame line[0, n) (line[0] is '$') and copies it out with a
 * NUL; returns the length, or 0 when it does not fit `capacity`. `line` must have room
 * for 5 more bytes. */
size_t magcal_internal_finish_frame(char* line, size_t n, char* buffer, size_t capacity);

/* The body [*body, *end) of a line magcal_protocol_parse() found to be a valid frame:
 * after its '$', before its '*'. */
void magcal_internal_frame_body(const char* line, const char** body, const char** end);
/* Copies the NUL-terminated `text` to p; returns its length. */
size_t magcal_internal_put(char* p, const char* text);

/* A $CAL frame body [body, end) (after '$', before '*', checksum verified): CALIBRATION
 * (with *out filled when not NULL), BAD_SYNTAX or BAD_VALUE. */
magcal_line_kind magcal_internal_parse_calibration_body(const char* body, const char* end,
                                                        magcal_cal_line* out);
/* True when [body, end) could begin a $CAL frame body (for partial lines). */
int magcal_internal_is_calibration_prefix(const char* body, const char* end);

/* An $IMU frame body [body, end) (after '$', before '*', checksum verified): INERTIAL
 * (with *out filled when not NULL), BAD_SYNTAX or BAD_VALUE. (inertial_lines.c) */
magcal_line_kind magcal_internal_parse_inertial_body(const char* body, const char* end,
                                                     magcal_inertial* out);
/* True when [body, end) could begin an $IMU frame body (for partial lines). */
int magcal_internal_is_inertial_prefix(const char* body, const char* end);

#endif /* MAGCAL_SRC_PROTOCOL_PROTOCOL_INTERNAL_H_ */
