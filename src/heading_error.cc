// Predicted heading error over the attitudes of use, the visited directions and the
// sphere. The maths is in docs/bound.md ("Predicted heading error").
#include "heading_error.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "uncertainty.h"

namespace magcal::internal {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDegreesPerRadian = 180.0 / kPi;
// Samples the per-sample averages use at most, evenly spaced through the log: the RMS
// over 2000 of them differs from that over all by well under 1 % for these smooth
// integrands, and it bounds the cost at large N.
constexpr Eigen::Index kMaxAveragedSamples = 2000;
// Headings per visited tilt for the attitudes of use, and samples (tilts) they are taken
// at: 8 headings resolve the heading error's variation with heading (a second-order
// trigonometric polynomial in the heading), 256 tilts its variation over the log.
constexpr int kHeadingsPerTilt = 8;
constexpr Eigen::Index kMaxTilts = 256;
// A field direction within this angle (radians, as cos of dip) of the vertical has no
// usable heading: left out of the averages.
constexpr double kMinHorizontalFraction = 0.05;

// Direction-error covariance at calibrated directions, for one fit.
class DirectionErrorModel {
 public:
  explicit DirectionErrorModel(const HeadingErrorInputs& inputs)
      : shape_inverse_(inputs.ellipsoid.shape.inverse()), covariance_(inputs.covariance) {}

  Eigen::Matrix3d at(const Eigen::Vector3d& u) const {
    return direction_error_covariance(shape_inverse_, covariance_, u);
  }

 private:
  Eigen::Matrix3d shape_inverse_;
  Matrix9d covariance_;
};

// E[heading^2] with the vertical's rotation about u unknown, at inclination `dip`.
double averaged_heading_variance(const Eigen::Matrix3d& c, double dip) {
  const double cos_dip = std::max(kMinHorizontalFraction, std::cos(dip));
  return c.trace() / (2.0 * cos_dip * cos_dip);
}

double rms_deg(double sum, double count) {
  return count > 0.0 ? std::sqrt(sum / count) * kDegreesPerRadian : 0.0;
}

bool usable(const Eigen::Vector3d& v) {
  const double n = v.squaredNorm();
  return n > 0.0 && std::isfinite(n);
}

}  // namespace

Eigen::Matrix3d direction_error_covariance(const Eigen::Matrix3d& shape_inverse,
                                          const Matrix9d& covariance,
                                          const Eigen::Vector3d& u) {
  Eigen::Matrix<double, 3, 9> jacobian;
  jacobian.leftCols<3>().setIdentity();
  jacobian.rightCols<6>() = shape_jacobian(u);
  const Eigen::Matrix3d projector = Eigen::Matrix3d::Identity() - u * u.transpose();
  const Eigen::Matrix<double, 3, 9> g = projector * shape_inverse * jacobian;
  return g * covariance * g.transpose();
}

double heading_variance(const Eigen::Vector3d& u, const Eigen::Vector3d& up,
                        const Eigen::Matrix3d& c) {
  const Eigen::Vector3d across = up.cross(u);
  const double horizontal = across.norm();  // |P_up u| = cos(dip) for unit u
  if (!(horizontal > kMinHorizontalFraction)) return 0.0;
  const Eigen::Vector3d k = across / horizontal;
  return k.dot(c * k) / (horizontal * horizontal);
}

HeadingErrorPrediction predict_heading_error(const HeadingErrorInputs& inputs) {
  const DirectionErrorModel model(inputs);
  const Eigen::Matrix3Xd& directions = *inputs.directions;
  const Eigen::Index n = directions.cols();
  HeadingErrorPrediction out;

  // Whole sphere, vertical unknown.
  {
    const Eigen::Matrix3Xd sphere = fibonacci_sphere(kSphereAverageDirections);
    double sum = 0.0;
    for (Eigen::Index i = 0; i < sphere.cols(); ++i) {
      sum += averaged_heading_variance(model.at(sphere.col(i)), inputs.context.inclination_rad);
    }
    out.sphere_deg = rms_deg(sum, static_cast<double>(sphere.cols()));
  }

  // Each sample's vertical: its own where known, else the sweep axis, else none.
  auto vertical_of = [&inputs](Eigen::Index i) -> std::optional<Eigen::Vector3d> {
    if (inputs.context.verticals != nullptr && usable(inputs.context.verticals->col(i))) {
      return inputs.context.verticals->col(i).normalized();
    }
    return inputs.context.sweep_axis;
  };

  // The visited directions.
  {
    const Eigen::Index stride = std::max<Eigen::Index>(1, n / kMaxAveragedSamples);
    double sum = 0.0, count = 0.0;
    for (Eigen::Index i = 0; i < n; i += stride) {
      if (!usable(directions.col(i))) continue;
      const Eigen::Vector3d u = directions.col(i).normalized();
      const Eigen::Matrix3d c = model.at(u);
      const std::optional<Eigen::Vector3d> up = vertical_of(i);
      sum += up ? heading_variance(u, *up, c)
                : averaged_heading_variance(c, inputs.context.inclination_rad);
      count += 1.0;
    }
    out.visited_deg = rms_deg(sum, count);
  }

  // The attitudes of use: every heading at each visited tilt, where the vertical is
  // known.
  const Eigen::Index tilt_stride = std::max<Eigen::Index>(1, n / kMaxTilts);
  double sum = 0.0, count = 0.0;
  for (Eigen::Index i = 0; i < n; i += tilt_stride) {
    const std::optional<Eigen::Vector3d> up = vertical_of(i);
    if (!up || !usable(directions.col(i))) continue;
    const Eigen::Vector3d u = directions.col(i).normalized();
    for (int h = 0; h < kHeadingsPerTilt; ++h) {
      const double heading = 2.0 * kPi * h / kHeadingsPerTilt;
      const Eigen::Vector3d turned = Eigen::AngleAxisd(heading, *up) * u;
      sum += heading_variance(turned, *up, model.at(turned));
      count += 1.0;
    }
  }
  if (count > 0.0) {
    out.envelope =
        inputs.context.verticals != nullptr ? UseEnvelope::kVertical : UseEnvelope::kSweepAxis;
    out.use_deg = rms_deg(sum, count);
  } else {
    out.envelope = UseEnvelope::kSphere;
    out.use_deg = out.sphere_deg;
  }
  return out;
}

}  // namespace magcal::internal
