// Applies a calibration with magcal/calibration.h alone: what AHRS code does. Links
// magcal::calibration (Eigen only). Exits non-zero when the result is wrong.
#include <cmath>
#include <cstdio>

#include "magcal/calibration.h"

int main() {
  magcal::Calibration calibration;
  calibration.offset = Eigen::Vector3d(10.0, -5.0, 2.0);
  calibration.soft_iron = Eigen::Vector3d(2.0, 1.0, 0.5).asDiagonal();
  const Eigen::Vector3d h = calibration.apply(Eigen::Vector3d(11.0, -3.0, 6.0));
  // h = W (m - b) = diag(2, 1, 0.5) (1, 2, 4) = (2, 2, 2), exactly in binary.
  if (h != Eigen::Vector3d(2.0, 2.0, 2.0)) {
    std::fprintf(stderr, "apply gave (%g, %g, %g), expected (2, 2, 2)\n", h.x(), h.y(),
                 h.z());
    return 1;
  }
  std::printf("calibration_only: ok\n");
  return 0;
}
