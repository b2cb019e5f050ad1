// Readers for the formats people log magnetometer data in.
//
// Accepted: the thesis's "MagX,MagY,MagZ" lines; comma, tab, semicolon or whitespace
// separated text; an optional header row with magnetometer columns found by name;
// timestamp or other leading columns; preamble lines before the header ("Fs,50.00");
// '#' comments; CRLF; a UTF-8 BOM; trailing blank lines. Numbers are parsed with
// std::from_chars. Malformed lines are skipped and counted (or fail with strict).
// These functions never throw for bad data: they return a ReadReport with a status.
#ifndef MAGCAL_READ_H_
#define MAGCAL_READ_H_

#include <istream>
#include <string>

#include "magcal/samples.h"

namespace magcal {

// Reads samples from a file; "-" reads standard input.
ReadReport read_samples(const std::string& path, const ReadOptions& options,
                        Samples* samples);

// Reads samples from a stream.
ReadReport read_samples(std::istream& input, const ReadOptions& options,
                        Samples* samples);

}  // namespace magcal

#endif  // MAGCAL_READ_H_
