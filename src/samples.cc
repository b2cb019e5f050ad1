#include "magcal/samples.h"

namespace magcal {

const char* to_string(ReadReport::Status status) {
  switch (status) {
    case ReadReport::Status::kOk:
      return "ok";
    case ReadReport::Status::kIoError:
      return "io error";
    case ReadReport::Status::kNoSamples:
      return "no samples";
    case ReadReport::Status::kMalformed:
      return "malformed";
    case ReadReport::Status::kBadColumns:
      return "bad columns";
    case ReadReport::Status::kLimit:
      return "limit";
    case ReadReport::Status::kInvalidOptions:
      return "invalid options";
  }
  return "unknown";
}

std::string ReadReport::BriefReport() const {
  if (!ok()) return std::string(to_string(status)) + ": " + message;
  std::string text = std::to_string(samples_kept) + " samples from " +
                     std::to_string(lines_total) +
                     (lines_total == 1 ? " line" : " lines");
  if (!message.empty()) text += "; " + message;
  return text;
}

}  // namespace magcal
