// Parsing an enumeration by the names its to_string() gives.
#ifndef MAGCAL_SRC_PARSE_NAME_H_
#define MAGCAL_SRC_PARSE_NAME_H_

#include <initializer_list>
#include <string>

namespace magcal::internal {

// The candidate whose to_string() is `text`, into *out; false (and *out untouched) when
// none is.
template <typename Enum>
bool parse_name(const std::string& text, std::initializer_list<Enum> candidates,
                Enum* out) {
  for (Enum candidate : candidates) {
    if (text == to_string(candidate)) {
      *out = candidate;
      return true;
    }
  }
  return false;
}

}  // namespace magcal::internal

#endif  // MAGCAL_SRC_PARSE_NAME_H_
