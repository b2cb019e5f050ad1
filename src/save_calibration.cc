// save_calibration() (json.h): the JSON through the one atomic writer (atomic_file.h).
#include <string>

#include "atomic_file.h"
#include "magcal/json.h"

namespace magcal {

SaveStatus save_calibration(const std::string& path, const Calibration& calibration,
                            bool overwrite, std::string* error) {
  return save_calibration(path, calibration, nullptr, nullptr, nullptr, overwrite, error);
}

SaveStatus save_calibration(const std::string& path, const Calibration& calibration,
                            const FitSummary* summary, const ReadReport* read_report,
                            const Samples* samples, bool overwrite, std::string* error) {
  std::string why;
  const SaveStatus status = [&] {
    const std::string text = to_json(calibration, summary, read_report, samples);
    internal::AtomicFile file;
    if (!file.open(path, &why)) return SaveStatus::kFailed;
    std::fwrite(text.data(), 1, text.size(), file.stream());
    if (!file.finish(&why)) return SaveStatus::kFailed;
    switch (file.publish(overwrite, &why)) {
      case internal::AtomicFile::Published::kYes:
        return SaveStatus::kSaved;
      case internal::AtomicFile::Published::kExists:
        why += " (not replaced without overwrite)";
        return SaveStatus::kExists;
      case internal::AtomicFile::Published::kInProgress:
        return SaveStatus::kInProgress;
      case internal::AtomicFile::Published::kFailed:
        break;
    }
    return SaveStatus::kFailed;
  }();
  if (status != SaveStatus::kSaved && error != nullptr) *error = why;
  return status;
}

}  // namespace magcal
