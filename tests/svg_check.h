// A small XML well-formedness check for the SVG tests (the python3 xml.etree ctest is the
// independent check; this one runs inside GoogleTest without python).
// Checks: one root element; tags nest and match; attribute values quoted, names unique
// per element; '&' only in the five predefined or numeric entities; no '<' in text or
// values; a prolog of <?...?> and comments only.
#ifndef MAGCAL_TESTS_SVG_CHECK_H_
#define MAGCAL_TESTS_SVG_CHECK_H_

#include <cctype>
#include <set>
#include <string>
#include <vector>

namespace magcal {
namespace test {

inline bool IsWellFormedXml(const std::string& xml, std::string* error) {
  auto fail = [&](const std::string& why, std::size_t at) {
    *error = why + " at byte " + std::to_string(at);
    return false;
  };
  auto is_name_char = [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' ||
           c == '.' || c == ':';
  };
  // Text or an attribute value: entities must be known, '<' never appears.
  auto check_text = [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) {
      if (xml[i] == '<') return fail("'<' in text", i);
      if (xml[i] != '&') continue;
      const std::size_t semi = xml.find(';', i);
      if (semi == std::string::npos || semi > end) return fail("unterminated entity", i);
      const std::string entity = xml.substr(i + 1, semi - i - 1);
      const bool numeric = entity.size() > 1 && entity[0] == '#';
      if (!numeric && entity != "amp" && entity != "lt" && entity != "gt" &&
          entity != "quot" && entity != "apos") {
        return fail("unknown entity &" + entity + ";", i);
      }
    }
    return true;
  };
  std::vector<std::string> open;
  int roots = 0;
  std::size_t i = 0;
  while (i < xml.size()) {
    if (xml[i] != '<') {
      const std::size_t next = std::min(xml.find('<', i), xml.size());
      if (open.empty()) {
        for (std::size_t k = i; k < next; ++k) {
          if (!std::isspace(static_cast<unsigned char>(xml[k]))) {
            return fail("text outside the root element", k);
          }
        }
      } else if (!check_text(i, next)) {
        return false;
      }
      i = next;
      continue;
    }
    if (xml.compare(i, 4, "<!--") == 0) {
      const std::size_t end = xml.find("-->", i + 4);
      if (end == std::string::npos) return fail("unterminated comment", i);
      i = end + 3;
      continue;
    }
    if (xml.compare(i, 2, "<?") == 0) {
      if (roots > 0 || !open.empty()) return fail("processing instruction after root", i);
      const std::size_t end = xml.find("?>", i + 2);
      if (end == std::string::npos) return fail("unterminated <?", i);
      i = end + 2;
      continue;
    }
    const bool closing = xml.compare(i, 2, "</") == 0;
    std::size_t k = i + (closing ? 2 : 1);
    const std::size_t name_begin = k;
    while (k < xml.size() && is_name_char(xml[k])) ++k;
    const std::string name = xml.substr(name_begin, k - name_begin);
    if (name.empty()) return fail("tag without a name", i);
    if (closing) {
      while (k < xml.size() && std::isspace(static_cast<unsigned char>(xml[k]))) ++k;
      if (k >= xml.size() || xml[k] != '>') return fail("malformed closing tag", i);
      if (open.empty() || open.back() != name)
        return fail("mismatched </" + name + ">", i);
      open.pop_back();
      i = k + 1;
      continue;
    }
    if (open.empty() && roots++ > 0) return fail("second root element <" + name + ">", i);
    std::set<std::string> attributes;
    bool self_closing = false;
    for (;;) {
      while (k < xml.size() && std::isspace(static_cast<unsigned char>(xml[k]))) ++k;
      if (k >= xml.size()) return fail("unterminated tag <" + name, i);
      if (xml[k] == '>') break;
      if (xml.compare(k, 2, "/>") == 0) {
        self_closing = true;
        ++k;
        break;
      }
      const std::size_t attribute_begin = k;
      while (k < xml.size() && is_name_char(xml[k])) ++k;
      const std::string attribute = xml.substr(attribute_begin, k - attribute_begin);
      if (attribute.empty()) return fail("bad character in tag <" + name, k);
      if (!attributes.insert(attribute).second) return fail("duplicate attribute", k);
      if (k >= xml.size() || xml[k] != '=') return fail("attribute without '='", k);
      ++k;
      if (k >= xml.size() || (xml[k] != '"' && xml[k] != '\'')) {
        return fail("unquoted attribute value", k);
      }
      const std::size_t value_end = xml.find(xml[k], k + 1);
      if (value_end == std::string::npos) return fail("unterminated attribute value", k);
      if (!check_text(k + 1, value_end)) return false;
      k = value_end + 1;
      if (k < xml.size() && !std::isspace(static_cast<unsigned char>(xml[k])) &&
          xml[k] != '>' && xml[k] != '/') {
        return fail("no space between attributes", k);
      }
    }
    if (!self_closing) open.push_back(name);
    i = k + 1;
  }
  if (!open.empty()) return fail("unclosed <" + open.back() + ">", xml.size());
  if (roots != 1) return fail("no root element", 0);
  return true;
}

}  // namespace test
}  // namespace magcal

#endif  // MAGCAL_TESTS_SVG_CHECK_H_
