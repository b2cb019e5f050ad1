// Writes the SVG report of 10^6 synthetic samples to argv[1], for the python3 xml.etree
// check (tests/check_svg.py). Exit 0 on success.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <random>
#include <string>

#include "magcal/plot.h"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: plot_svg_sample OUT.svg\n");
    return 2;
  }
  magcal::Calibration truth;
  truth.offset = Eigen::Vector3d(-14.27, 0.37, -74.57);
  truth.soft_iron << 1.02, 0.03, -0.02, 0.03, 0.97, 0.04, -0.02, 0.04, 1.11;
  truth.field_strength = 45.0;
  truth.raw_units = truth.field_units = "uT";
  // Directions over the upper two thirds of the sphere, so the map has empty cells.
  std::mt19937_64 rng(7);
  std::normal_distribution<double> normal;
  const Eigen::Matrix3d W_inverse = truth.soft_iron.inverse();
  Eigen::Matrix3Xd raw(3, 1000000);
  for (Eigen::Index i = 0; i < raw.cols(); ++i) {
    Eigen::Vector3d u(normal(rng), normal(rng), normal(rng));
    u.normalize();
    if (u.z() < -0.3) u.z() = -u.z();
    raw.col(i) = truth.offset + truth.field_strength * W_inverse * u +
                 0.3 * Eigen::Vector3d(normal(rng), normal(rng), normal(rng));
  }
  magcal::PlotOptions options;
  options.title = "synthetic & <escaped> sample";
  options.subtitle = "truth calibration";
  std::string svg, error;
  if (!magcal::plot_svg(raw, truth, options, &svg, &error)) {
    std::fprintf(stderr, "plot_svg: %s\n", error.c_str());
    return 1;
  }
  std::ofstream(argv[1]) << svg;
  return 0;
}
