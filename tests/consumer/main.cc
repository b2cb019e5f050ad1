// A program outside magcal that links magcal::magcal. Exits non-zero when a library call
// gives a wrong answer.
#include <cstdio>
#include <cstring>
#include <string>

#include "magcal/calibration.h"
#include "magcal/export.h"
#include "magcal/version.h"

int main() {
  if (std::strcmp(magcal::version(), MAGCAL_VERSION_STRING) != 0) {
    std::fprintf(stderr, "library %s, header %s\n", magcal::version(),
                 MAGCAL_VERSION_STRING);
    return 1;
  }
  magcal::Calibration calibration;
  calibration.offset = Eigen::Vector3d(1.0, 2.0, 3.0);
  std::string header, error;
  if (!magcal::to_c_header(calibration, magcal::ExportInfo(), &header, &error) ||
      header.find("#define MAGCAL_CAL_OFFSET {1.0f, 2.0f, 3.0f}") == std::string::npos) {
    std::fprintf(stderr, "to_c_header: %s\n%s\n", error.c_str(), header.c_str());
    return 1;
  }
  std::printf("consumer: magcal %s ok\n", magcal::version());
  return 0;
}
