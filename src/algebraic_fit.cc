// Algebraic ellipsoid fit. The maths is in docs/algebraic_fit.md.
#include "algebraic_fit.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

#include "gram_sum.h"
#include "printf_string.h"
#include "robust_statistics.h"

namespace magcal::internal {
namespace {

// Thresholds of the degeneracy checks. They are properties of the data's geometry, not
// tuning knobs, so they live here with their reasons rather than in FitOptions.
//
// Identical samples: the scatter's largest standard deviation is below this fraction of
// the samples' magnitude (or exactly zero): round-off of a constant column.
constexpr double kIdenticalRelativeSpread = 1e-12;
// Static noise: the samples' largest standard deviation is below 1 % of the mean sample
// magnitude. A turning sensor sweeps its field vector over tens of degrees; with an
// offset of 4x the field the mean magnitude is at most 5 F, so 1 % of it is under 0.05 F
// (3 degrees of turn): nothing anyone would call a calibration motion.
constexpr double kStaticRelativeSpread = 1e-2;
// Collinear / coplanar: the second or third scatter standard deviation is below 1 % of
// the largest. A flat yaw-only sweep with 20 degrees of tilt still has about 50 %; below
// 1 % the thickness is noise and the quadric is undetermined across it.
constexpr double kFlatRelativeSpread = 1e-2;
// The normal equations are solved on centred, unit-RMS data; a reciprocal condition
// number below this means the design matrix is rank deficient to round-off.
constexpr double kMinNormalReciprocalCondition = 1e-13;
// The fitted quadric's matrix must have all eigenvalues above this fraction of the
// largest to count as an ellipsoid (a ratio of semi-axes of 1e4 is no magnetometer).
constexpr double kMinEigenvalueRatio = 1e-8;

// Design-matrix row for normalised sample x; the right-hand side is |x|^2.
//   sphere:    |x|^2 = 2 g.x + d
//   diagonal:  |x|^2 = u1 (x^2+y^2-2z^2) + u2 (x^2+z^2-2y^2) + 2 g.x + d
//   symmetric: as diagonal plus 2 u3 xy + 2 u4 xz + 2 u5 yz
// (Petrov's trace-constrained form: the quadric's matrix has trace 3, which excludes the
// trivial zero solution without an eigenproblem.)
template <int kUnknowns>
Eigen::Matrix<double, kUnknowns, 1> design_row(const Eigen::Vector3d& x) {
  Eigen::Matrix<double, kUnknowns, 1> row;
  const double xx = x.x() * x.x(), yy = x.y() * x.y(), zz = x.z() * x.z();
  if constexpr (kUnknowns == 4) {
    row << 2 * x.x(), 2 * x.y(), 2 * x.z(), 1.0;
  } else if constexpr (kUnknowns == 6) {
    row << xx + yy - 2 * zz, xx + zz - 2 * yy, 2 * x.x(), 2 * x.y(), 2 * x.z(), 1.0;
  } else {
    row << xx + yy - 2 * zz, xx + zz - 2 * yy, 2 * x.x() * x.y(), 2 * x.x() * x.z(),
        2 * x.y() * x.z(), 2 * x.x(), 2 * x.y(), 2 * x.z(), 1.0;
  }
  return row;
}

// Solves the normal equations of the linear least-squares problem. Returns false when
// the design matrix is rank deficient.
template <int kUnknowns>
bool solve_linear(const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
                  const Eigen::Vector3d& centre, double scale,
                  Eigen::VectorXd* solution) {
  using Vector = Eigen::Matrix<double, kUnknowns, 1>;
  using Matrix = Eigen::Matrix<double, kUnknowns, kUnknowns>;
  // The normal equations, 256 design rows per matrix product.
  GramSum<kUnknowns, 256> sums;
  for (Eigen::Index i = 0; i < raw.cols(); ++i) {
    const Eigen::Vector3d x = (raw.col(i) - centre) / scale;
    sums.add(design_row<kUnknowns>(x), x.squaredNorm());
  }
  const Matrix& normal = sums.gram();
  const Vector& rhs = sums.rhs();
  // Jacobi-scale before judging the condition: the columns differ in size.
  const Vector diagonal = normal.diagonal();
  if (!(diagonal.minCoeff() > 0.0)) return false;
  const Vector inv_sqrt = diagonal.cwiseSqrt().cwiseInverse();
  const Matrix scaled = inv_sqrt.asDiagonal() * normal * inv_sqrt.asDiagonal();
  const Eigen::SelfAdjointEigenSolver<Matrix> eigen(scaled, Eigen::EigenvaluesOnly);
  const double largest = eigen.eigenvalues().maxCoeff();
  if (!(eigen.eigenvalues().minCoeff() > kMinNormalReciprocalCondition * largest)) {
    return false;
  }
  const Eigen::LDLT<Matrix> ldlt(scaled);
  const Vector y = ldlt.solve(inv_sqrt.asDiagonal() * rhs);
  *solution = inv_sqrt.asDiagonal() * y;
  return solution->allFinite();
}

}  // namespace

FitStatus check_degenerate(const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
                           std::int64_t min_samples, std::string* message,
                           std::int64_t* sample) {
  auto fail = [message, sample](FitStatus status, std::string why,
                                std::int64_t index = -1) {
    if (message != nullptr) *message = std::move(why);
    if (sample != nullptr) *sample = index;
    return status;
  };
  if (sample != nullptr) *sample = -1;
  const Eigen::Index n = raw.cols();
  if (n < min_samples || n < 1) {
    return fail(FitStatus::kTooFewSamples,
                "only " + std::to_string(n) + " samples, at least " +
                    std::to_string(std::max<std::int64_t>(min_samples, 1)) +
                    " needed: log while turning the sensor through all orientations");
  }
  for (Eigen::Index i = 0; i < n; ++i) {
    if (!raw.col(i).allFinite()) {
      return fail(FitStatus::kDegenerate,
                  "sample " + std::to_string(i) + " has a non-finite value", i);
    }
  }
  // Magnitudes as the largest absolute component: exact whatever the values (no square
  // to overflow) and within sqrt(3) of the norm. The median is the typical magnitude.
  {
    std::vector<double> sizes(static_cast<std::size_t>(n));
    for (Eigen::Index i = 0; i < n; ++i) {
      sizes[static_cast<std::size_t>(i)] = raw.col(i).cwiseAbs().maxCoeff();
    }
    const double typical = median_in_place(&sizes);
    if (typical == 0.0) {
      return fail(FitStatus::kDegenerate,
                  "more than half of the samples are (0, 0, 0): the sensor was not "
                  "read; check its wiring, power and data-ready handling");
    }
    if (!(typical >= kMinTypicalMagnitude && typical <= kMaxTypicalMagnitude)) {
      return fail(
          FitStatus::kDegenerate,
          printf_string("the typical sample magnitude %.3g is outside %.0e to %.0e: "
                        "these are not magnetometer readings in any unit; check the "
                        "columns and the unit",
                        typical, kMinTypicalMagnitude, kMaxTypicalMagnitude));
    }
    for (Eigen::Index i = 0; i < n; ++i) {
      const double size = raw.col(i).cwiseAbs().maxCoeff();
      if (size > kMaxMagnitudeOverTypical * typical) {
        return fail(
            FitStatus::kDegenerate,
            "sample " + std::to_string(i) +
                printf_string(" has magnitude %.3g, %.3g times the typical %.3g: not a "
                              "field reading (a magnetometer's range is about 100 "
                              "times the Earth's field); remove it",
                              size, size / typical, typical),
            i);
      }
    }
  }
  // One pass, no N-sized temporaries (10^6 samples must stay within the memory budget).
  const Eigen::Vector3d mean = raw.rowwise().mean();
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  double magnitude = 0.0;
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Vector3d centred = raw.col(i) - mean;
    scatter += centred * centred.transpose();
    magnitude += raw.col(i).norm();
  }
  scatter /= static_cast<double>(n);
  magnitude /= static_cast<double>(n);
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(scatter,
                                                             Eigen::EigenvaluesOnly);
  // Ascending: sd(0) smallest.
  const Eigen::Vector3d sd = eigen.eigenvalues().cwiseMax(0.0).cwiseSqrt();
  if (!(sd(2) > kIdenticalRelativeSpread * magnitude) || sd(2) == 0.0) {
    return fail(FitStatus::kDegenerate,
                "all samples are identical (to 1 part in 1e12): the sensor output did "
                "not change");
  }
  if (sd(2) < kStaticRelativeSpread * magnitude) {
    return fail(
        FitStatus::kDegenerate,
        printf_string("the samples vary by only %.3g %% of their magnitude (static "
                      "noise): the sensor was not turned; rotate it through all "
                      "orientations while logging",
                      100.0 * sd(2) / magnitude));
  }
  if (sd(1) < kFlatRelativeSpread * sd(2)) {
    return fail(
        FitStatus::kDegenerate,
        printf_string("the samples are collinear (spread %.3g %% of their extent "
                      "across the line): turn the sensor about more than one axis",
                      100.0 * sd(1) / sd(2)));
  }
  if (sd(0) < kFlatRelativeSpread * sd(2)) {
    return fail(
        FitStatus::kDegenerate,
        printf_string("the samples are coplanar (thickness %.3g %% of their extent): "
                      "a single-axis sweep cannot determine a calibration; tilt the "
                      "sensor through all orientations",
                      100.0 * sd(0) / sd(2)));
  }
  if (message != nullptr) message->clear();
  return FitStatus::kOk;
}

AlgebraicFit algebraic_fit(const Eigen::Ref<const Eigen::Matrix3Xd>& raw, Model model) {
  AlgebraicFit result;
  if (model == Model::kAuto) model = Model::kSymmetric;
  // One unknown of the linear system per model parameter (4, 6 or 9).
  const int k = parameter_count(model);
  if (raw.cols() < k + 1) {
    result.status = FitStatus::kTooFewSamples;
    result.message = "only " + std::to_string(raw.cols()) + " samples, the " +
                     std::string(to_string(model)) + " model needs at least " +
                     std::to_string(k + 1);
    return result;
  }
  // Normalise: centre at the mean, unit RMS distance. Keeps the 4th-order design
  // columns near 1 whatever the offset and units.
  const Eigen::Vector3d centre = raw.rowwise().mean();
  double scale = 0.0;
  for (Eigen::Index i = 0; i < raw.cols(); ++i) {
    scale += (raw.col(i) - centre).squaredNorm();
  }
  scale = std::sqrt(scale / static_cast<double>(raw.cols()));
  if (!(scale > 0.0) || !std::isfinite(scale)) {
    result.status = FitStatus::kDegenerate;
    result.message = "the samples have no spread";
    return result;
  }
  Eigen::VectorXd u;
  bool solved = false;
  switch (model) {
    case Model::kSphere:
      solved = solve_linear<4>(raw, centre, scale, &u);
      break;
    case Model::kDiagonal:
      solved = solve_linear<6>(raw, centre, scale, &u);
      break;
    default:
      solved = solve_linear<9>(raw, centre, scale, &u);
      break;
  }
  if (!solved) {
    result.status = FitStatus::kDegenerate;
    result.message =
        "the samples do not determine a " + std::string(to_string(model)) +
        " ellipsoid (rank-deficient fit): turn the sensor through more orientations";
    return result;
  }
  // Quadric x^T A x + 2 g^T x + d = 0 in normalised coordinates.
  Eigen::Matrix3d a = Eigen::Matrix3d::Identity();
  Eigen::Vector3d g;
  double d = 0.0;
  if (model == Model::kSphere) {
    g = -u.head<3>();
    d = -u(3);
  } else {
    a(0, 0) = 1.0 - u(0) - u(1);
    a(1, 1) = 1.0 - u(0) + 2.0 * u(1);
    a(2, 2) = 1.0 + 2.0 * u(0) - u(1);
    if (model == Model::kSymmetric) {
      a(0, 1) = a(1, 0) = -u(2);
      a(0, 2) = a(2, 0) = -u(3);
      a(1, 2) = a(2, 1) = -u(4);
    }
    g = -u.segment<3>(k - 4);
    d = -u(k - 1);
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> a_eigen(a);
  const Eigen::Vector3d a_values = a_eigen.eigenvalues();
  if (!(a_values(0) > kMinEigenvalueRatio * a_values(2))) {
    result.status = FitStatus::kNotEllipsoid;
    result.message = printf_string(
        "the fitted quadric is not an ellipsoid (eigenvalues %.3g, %.3g, %.3g): the "
        "samples do not cover enough directions, or the field was disturbed",
        a_values(0), a_values(1), a_values(2));
    return result;
  }
  // Centre x0 = -A^-1 g; then (x - x0)^T A (x - x0) = x0^T A x0 - d =: level.
  const Eigen::Vector3d x0 =
      -a_eigen.eigenvectors() *
      (a_eigen.eigenvectors().transpose() * g).cwiseQuotient(a_values);
  const double level = x0.dot(a * x0) - d;
  if (!(level > 0.0) || !std::isfinite(level)) {
    result.status = FitStatus::kNotEllipsoid;
    result.message =
        "the fitted quadric is an empty (imaginary) ellipsoid: the samples do not lie "
        "on an ellipsoid";
    return result;
  }
  // Shape M = (A / level)^(-1/2), so x = x0 + M u with |u| = 1; back to raw units.
  const Eigen::Vector3d semi_axes = (level * a_values.cwiseInverse()).cwiseSqrt();
  result.centre = centre + scale * x0;
  result.shape = scale * a_eigen.eigenvectors() * semi_axes.asDiagonal() *
                 a_eigen.eigenvectors().transpose();
  result.shape = 0.5 * (result.shape + result.shape.transpose()).eval();
  if (!result.centre.allFinite() || !result.shape.allFinite()) {
    result.status = FitStatus::kNotEllipsoid;
    result.message = "the algebraic fit produced non-finite numbers";
    return result;
  }
  result.status = FitStatus::kOk;
  result.message.clear();
  return result;
}

// Relative residuals |M^-1 (m - c)| - 1 of every sample.
Eigen::VectorXd relative_residuals(const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
                                   const Ellipsoid& ellipsoid) {
  const Eigen::Matrix3d inverse = ellipsoid.shape.inverse();
  Eigen::VectorXd residuals(raw.cols());
  for (Eigen::Index i = 0; i < raw.cols(); ++i) {
    residuals(i) = (inverse * (raw.col(i) - ellipsoid.centre)).norm() - 1.0;
  }
  return residuals;
}

// A sphere about the samples' robust centre with their median distance as radius: the
// seed of the trimming when no algebraic fit of all samples is an ellipsoid.
AlgebraicFit robust_sphere(const Eigen::Ref<const Eigen::Matrix3Xd>& raw) {
  AlgebraicFit seed;
  seed.centre = robust_centre(raw);
  std::vector<double> distances(static_cast<std::size_t>(raw.cols()));
  for (Eigen::Index i = 0; i < raw.cols(); ++i) {
    distances[static_cast<std::size_t>(i)] = (raw.col(i) - seed.centre).norm();
  }
  const double radius = median_in_place(&distances);
  if (!(radius > 0.0) || !std::isfinite(radius)) return seed;  // kDegenerate
  seed.shape = radius * Eigen::Matrix3d::Identity();
  seed.status = FitStatus::kOk;
  return seed;
}

// Iteratively trimmed algebraic fit: refit without the samples farther than
// robust.start_trim_sigmas robust sigmas of the relative residual from `fit`, until a
// round trims no new sample (at most robust.start_trim_rounds rounds). Outliers inside
// the sample cloud, which the gross-reading test cannot see, pull the quartic algebraic
// residual as hard as far ones; the trimmed fits converge on the ellipsoid of the rest.
AlgebraicFit trimmed_fit(const Eigen::Ref<const Eigen::Matrix3Xd>& raw, Model model,
                         AlgebraicFit fit, const FitOptions& options) {
  Eigen::Index trimmed = -1;
  for (int round = 0; round < options.robust.start_trim_rounds; ++round) {
    const Eigen::VectorXd residuals = relative_residuals(raw, fit);
    const double limit = options.robust.start_trim_sigmas * robust_sigma(residuals);
    std::vector<Eigen::Index> kept;
    kept.reserve(static_cast<std::size_t>(raw.cols()));
    for (Eigen::Index i = 0; i < raw.cols(); ++i) {
      if (std::abs(residuals(i)) <= limit) kept.push_back(i);
    }
    const Eigen::Index now = raw.cols() - static_cast<Eigen::Index>(kept.size());
    if (now == trimmed || static_cast<std::int64_t>(kept.size()) < options.min_samples) {
      break;
    }
    trimmed = now;
    Eigen::Matrix3Xd subset(3, static_cast<Eigen::Index>(kept.size()));
    for (std::size_t k = 0; k < kept.size(); ++k) {
      subset.col(static_cast<Eigen::Index>(k)) = raw.col(kept[k]);
    }
    const AlgebraicFit next = algebraic_fit(subset, model);
    if (next.status != FitStatus::kOk) break;
    fit = next;
  }
  return fit;
}

// The median |relative residual| of the samples about a fit.
double median_residual(const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
                       const AlgebraicFit& fit) {
  Eigen::VectorXd residuals = relative_residuals(raw, fit).cwiseAbs();
  std::vector<double> values(residuals.data(), residuals.data() + residuals.size());
  return median_in_place(&values);
}

AlgebraicFit algebraic_start(const Eigen::Ref<const Eigen::Matrix3Xd>& raw, Model model,
                             const FitOptions& options) {
  const double max_residual = options.robust.max_median_relative_residual;
  AlgebraicFit algebraic = algebraic_fit(raw, model);
  // A failure of the data itself (too few, collinear, coplanar) stays a failure.
  if (algebraic.status != FitStatus::kOk &&
      algebraic.status != FitStatus::kNotEllipsoid) {
    return algebraic;
  }
  double residual = std::numeric_limits<double>::infinity();
  if (algebraic.status == FitStatus::kOk) {
    algebraic = trimmed_fit(raw, model, algebraic, options);
    residual = median_residual(raw, algebraic);
  }
  if (!(residual <= max_residual)) {
    // Gross readings can make the quadric of all samples no ellipsoid at all, or pull it
    // onto them (200 overflow markers at one point 21 radii away hold the quadric
    // there): seed the trimming from a robust sphere instead, which they do not move.
    const AlgebraicFit seed = robust_sphere(raw);
    if (seed.status == FitStatus::kOk) {
      const AlgebraicFit rescued = trimmed_fit(raw, model, seed, options);
      const double rescued_residual =
          rescued.status == FitStatus::kOk &&
                  !(rescued.centre == seed.centre && rescued.shape == seed.shape)
              ? median_residual(raw, rescued)
              : std::numeric_limits<double>::infinity();
      if (rescued_residual < residual) {
        algebraic = rescued;
        residual = rescued_residual;
      }
    }
    if (algebraic.status != FitStatus::kOk) return algebraic;
  }
  if (!(residual <= max_residual)) {
    algebraic.status = FitStatus::kDegenerate;
    algebraic.message = printf_string(
        "the samples do not lie on an ellipsoid (median distance %.0f %% of its "
        "radius): static noise or a disturbed field; log again away from iron",
        100.0 * residual);
  }
  return algebraic;
}

}  // namespace magcal::internal
