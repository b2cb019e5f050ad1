// Predicted heading error over the attitudes of use, the visited directions and the
// sphere. The maths is in docs/bound.md ("Predicted heading error").
#include "heading_error.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "gram_sum.h"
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

double cos_inclination(double dip) {
  return std::max(kMinHorizontalFraction, std::cos(dip));
}

bool usable(const Eigen::Vector3d& v) {
  const double n = v.squaredNorm();
  return n > 0.0 && std::isfinite(n);
}

// Mean of v_i v_i^T over the added terms (a term with no usable heading counts and adds
// no row; an averaged term adds two).
class FormSum {
 public:
  explicit FormSum(const Eigen::Matrix3d& shape_inverse)
      : shape_inverse_(shape_inverse) {}

  // The heading term at u with vertical `up`: (k . e)^2 / cos^2(dip)
  // (heading_variance()).
  void add_heading(const Eigen::Vector3d& u, const Eigen::Vector3d& up) {
    count_ += 1.0;
    const Eigen::Vector3d across = up.cross(u);
    const double horizontal = across.norm();
    if (!(horizontal > kMinHorizontalFraction)) return;
    sum_.add(direction_sensitivity(shape_inverse_, u, across / horizontal) / horizontal);
  }

  // The averaged term |e|^2 / (2 cos^2 inclination) at u, vertical unknown: the two
  // directions perpendicular to u.
  void add_averaged(const Eigen::Vector3d& u, double scale) {
    count_ += 1.0;
    add_direction_error_rows(shape_inverse_, u, scale, &sum_);
  }

  double count() const { return count_; }

  Matrix9d mean() {
    return count_ > 0.0 ? Matrix9d(sum_.gram() / count_) : Matrix9d::Zero();
  }

 private:
  Eigen::Matrix3d shape_inverse_;
  GramSum<9, kDirectionRowChunk> sum_;
  double count_ = 0.0;
};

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

HeadingErrorForms heading_error_forms(const Ellipsoid& ellipsoid,
                                      const Eigen::Matrix3Xd& directions,
                                      const HeadingContext& context) {
  const Eigen::Matrix3d shape_inverse = ellipsoid.shape.inverse();
  const Eigen::Index n = directions.cols();
  const double cos_dip = cos_inclination(context.inclination_rad);
  // sqrt(1 / (2 cos^2)) on each of the two rows of an averaged term.
  const double averaged = 1.0 / (std::sqrt(2.0) * cos_dip);
  HeadingErrorForms forms;

  // Whole sphere, vertical unknown: the direction error's form over 2 cos^2 inclination.
  forms.direction = direction_error_quadratic_form(ellipsoid.shape);
  forms.sphere = forms.direction / (2.0 * cos_dip * cos_dip);

  // Each sample's vertical: its own where known, else the sweep axis, else none.
  auto vertical_of = [&context](Eigen::Index i) -> std::optional<Eigen::Vector3d> {
    if (context.verticals != nullptr && usable(context.verticals->col(i))) {
      return context.verticals->col(i).normalized();
    }
    return context.sweep_axis;
  };

  // The visited directions.
  {
    FormSum sum(shape_inverse);
    const Eigen::Index stride = std::max<Eigen::Index>(1, n / kMaxAveragedSamples);
    for (Eigen::Index i = 0; i < n; i += stride) {
      if (!usable(directions.col(i))) continue;
      const Eigen::Vector3d u = directions.col(i).normalized();
      const std::optional<Eigen::Vector3d> up = vertical_of(i);
      if (up) {
        sum.add_heading(u, *up);
      } else {
        sum.add_averaged(u, averaged);
      }
    }
    forms.visited = sum.mean();
  }

  // The attitudes of use: every heading at each visited tilt, where the vertical is
  // known.
  FormSum sum(shape_inverse);
  const Eigen::Index tilt_stride = std::max<Eigen::Index>(1, n / kMaxTilts);
  for (Eigen::Index i = 0; i < n; i += tilt_stride) {
    const std::optional<Eigen::Vector3d> up = vertical_of(i);
    if (!up || !usable(directions.col(i))) continue;
    const Eigen::Vector3d u = directions.col(i).normalized();
    for (int h = 0; h < kHeadingsPerTilt; ++h) {
      const double heading = 2.0 * kPi * h / kHeadingsPerTilt;
      sum.add_heading(Eigen::AngleAxisd(heading, *up) * u, *up);
    }
  }
  if (sum.count() > 0.0) {
    forms.envelope =
        context.verticals != nullptr ? UseEnvelope::kVertical : UseEnvelope::kSweepAxis;
    forms.use = sum.mean();
  } else {
    forms.envelope = UseEnvelope::kSphere;
    forms.use = forms.sphere;
  }
  return forms;
}

double figure_deg(const Matrix9d& form, const Matrix9d& covariance) {
  return std::sqrt(std::max(0.0, form.cwiseProduct(covariance).sum())) *
         kDegreesPerRadian;
}

HeadingErrorPrediction predict_heading_error(const HeadingErrorForms& forms,
                                             const Matrix9d& covariance) {
  HeadingErrorPrediction out;
  out.envelope = forms.envelope;
  out.use_deg = figure_deg(forms.use, covariance);
  out.visited_deg = figure_deg(forms.visited, covariance);
  out.sphere_deg = figure_deg(forms.sphere, covariance);
  return out;
}

HeadingErrorPrediction predict_heading_error(const HeadingErrorInputs& inputs) {
  return predict_heading_error(
      heading_error_forms(inputs.ellipsoid, *inputs.directions, inputs.context),
      inputs.covariance);
}

}  // namespace magcal::internal
