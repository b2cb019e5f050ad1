// Whether two paths name one file (header-only, shared by the apps).
#ifndef MAGCAL_APPS_COMMON_SAME_FILE_H_
#define MAGCAL_APPS_COMMON_SAME_FILE_H_

#include <filesystem>
#include <string>
#include <system_error>

namespace magcal_apps {

// True when a and b name the same file, existing or not: the same path once made
// absolute and normalised, or (for existing files) the same inode, so that "./x", a
// symlink and a hard link count too. An output must never be written over the input or
// over another output.
inline bool same_file(const std::string& a, const std::string& b) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (fs::equivalent(a, b, ec) && !ec) return true;
  const fs::path absolute_a = fs::absolute(a, ec);
  if (ec) return a == b;
  const fs::path absolute_b = fs::absolute(b, ec);
  if (ec) return a == b;
  const fs::path canonical_a = fs::weakly_canonical(absolute_a, ec);
  if (ec) return a == b;
  const fs::path canonical_b = fs::weakly_canonical(absolute_b, ec);
  if (ec) return a == b;
  return canonical_a == canonical_b;
}

}  // namespace magcal_apps

#endif  // MAGCAL_APPS_COMMON_SAME_FILE_H_
