// Parsing an enumeration by the names its to_string() gives, and a name table that
// serves both ways.
#ifndef MAGCAL_SRC_PARSE_NAME_H_
#define MAGCAL_SRC_PARSE_NAME_H_

#include <cstddef>
#include <initializer_list>
#include <string>
#include <utility>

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

// A value's name in a table of (value, name) pairs, "unknown" when absent.
template <typename Enum, std::size_t N>
const char* name_in(const std::pair<Enum, const char*> (&names)[N], Enum value) {
  for (const auto& [candidate, name] : names) {
    if (candidate == value) return name;
  }
  return "unknown";
}

// The value named `text` in the table, into *out; false (and *out untouched) when none.
template <typename Enum, std::size_t N>
bool parse_in(const std::pair<Enum, const char*> (&names)[N], const std::string& text,
              Enum* out) {
  for (const auto& [candidate, name] : names) {
    if (text == name) {
      *out = candidate;
      return true;
    }
  }
  return false;
}

}  // namespace magcal::internal

#endif  // MAGCAL_SRC_PARSE_NAME_H_
