#include "support/peer_fits.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <algorithm>
#include <cassert>
#include <random>

namespace magcal::test_support {
namespace {

using Matrix9d = Eigen::Matrix<double, 9, 9>;
using Vector10d = Eigen::Matrix<double, 10, 1>;
using Matrix10d = Eigen::Matrix<double, 10, 10>;

// Marks fit usable when its calibration passes Calibration::Validate, else says why.
void validate(PeerFit* fit) {
  std::string why;
  fit->usable = fit->calibration.Validate(&why);
  if (!fit->usable) fit->message = "invalid calibration: " + why;
  fit->accepted = fit->usable;
}

// magcal's convention from a matrix W_field that maps raw samples to |h| = field:
// det(W) = 1 and field_strength = field / cbrt(det W_field).
Calibration normalised(const Eigen::Vector3d& offset, const Eigen::Matrix3d& W_field,
                       double field) {
  const double cube_root = std::cbrt(W_field.determinant());
  Calibration calibration;
  calibration.offset = offset;
  calibration.soft_iron = W_field / cube_root;
  calibration.soft_iron =
      0.5 * (calibration.soft_iron + calibration.soft_iron.transpose()).eval();
  calibration.field_strength = field / cube_root;
  return calibration;
}

Eigen::Matrix3d soft_iron_of(const CalibratedSpaceParameters& p) {
  Eigen::Matrix3d W;
  W << p(3), p(4), p(5), p(4), p(6), p(7), p(5), p(7), p(8);
  return W;
}

// Sum of squared residuals, and (when asked) the normal equations J^T J, J^T r.
double calibrated_space_cost(const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
                             const CalibratedSpaceParameters& p, Matrix9d* JtJ,
                             CalibratedSpaceParameters* Jtr) {
  if (JtJ != nullptr) JtJ->setZero();
  if (Jtr != nullptr) Jtr->setZero();
  double cost = 0.0;
  CalibratedSpaceParameters J;
  for (Eigen::Index i = 0; i < raw.cols(); ++i) {
    const double r =
        calibrated_space_residual(p, raw.col(i), JtJ != nullptr ? &J : nullptr);
    cost += r * r;
    if (JtJ != nullptr) {
      JtJ->selfadjointView<Eigen::Lower>().rankUpdate(J);
      *Jtr += r * J;
    }
  }
  if (JtJ != nullptr) *JtJ = JtJ->selfadjointView<Eigen::Lower>();
  return cost;
}

Eigen::Matrix3d symmetric_sqrt(const Eigen::Matrix3d& A) {
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(A);
  const Eigen::Matrix3d root = eigen.eigenvectors() *
                               eigen.eigenvalues().cwiseSqrt().asDiagonal() *
                               eigen.eigenvectors().transpose();
  return 0.5 * (root + root.transpose());
}

}  // namespace

PeerFit algebraic_peer(const Eigen::Ref<const Eigen::Matrix3Xd>& raw) {
  FitOptions options;
  options.refine = false;
  options.min_coverage = 0.0;
  options.max_heading_error_deg = std::numeric_limits<double>::max();
  const FitSummary summary = fit(raw, options);
  PeerFit peer;
  peer.method = "algebraic";
  const bool filled = summary.ok() || summary.status == FitStatus::kIllConditioned;
  if (!filled) {
    peer.message = std::string(to_string(summary.status)) + ": " + summary.message;
    return peer;
  }
  peer.calibration = summary.calibration;
  validate(&peer);
  return peer;
}

double calibrated_space_residual(const CalibratedSpaceParameters& p,
                                 const Eigen::Vector3d& raw,
                                 CalibratedSpaceParameters* J_residual_parameters) {
  const Eigen::Matrix3d W = soft_iron_of(p);
  const Eigen::Vector3d d = raw - p.head<3>();
  const Eigen::Vector3d h = W * d;
  const double norm = h.norm();
  if (J_residual_parameters != nullptr) {
    assert(norm > 0.0);
    const Eigen::Vector3d u = h / norm;
    CalibratedSpaceParameters& J = *J_residual_parameters;
    J.head<3>() = -(W * u);  // W symmetric: W^T u = W u
    J(3) = u(0) * d(0);
    J(4) = u(0) * d(1) + u(1) * d(0);
    J(5) = u(0) * d(2) + u(2) * d(0);
    J(6) = u(1) * d(1);
    J(7) = u(1) * d(2) + u(2) * d(1);
    J(8) = u(2) * d(2);
  }
  return norm - 1.0;
}

PeerFit calibrated_space_peer(const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
                              const CalibratedSpaceOptions& options) {
  PeerFit peer = algebraic_peer(raw);
  peer.method = "calibrated-space";
  if (!peer.usable) {
    peer.message = "the algebraic start failed: " + peer.message;
    peer.accepted = false;
    return peer;
  }
  CalibratedSpaceParameters p;
  const Eigen::Matrix3d W_start =
      peer.calibration.soft_iron / peer.calibration.field_strength;
  p << peer.calibration.offset, W_start(0, 0), W_start(0, 1), W_start(0, 2),
      W_start(1, 1), W_start(1, 2), W_start(2, 2);
  Matrix9d JtJ;
  CalibratedSpaceParameters Jtr;
  double cost = calibrated_space_cost(raw, p, &JtJ, &Jtr);
  // Marquardt's damping, relative to the diagonal: the offset (raw units) and W (1/raw
  // units) differ by the field squared in scale.
  double lambda = 1e-4;
  bool converged = cost == 0.0;
  int iteration = 0;
  for (; iteration < options.max_iterations && !converged; ++iteration) {
    bool stepped = false;
    while (!stepped && lambda < 1e12) {
      Matrix9d damped = JtJ;
      damped.diagonal() *= 1.0 + lambda;
      const CalibratedSpaceParameters step = -damped.ldlt().solve(Jtr);
      const CalibratedSpaceParameters next = p + step;
      const double next_cost = calibrated_space_cost(raw, next, nullptr, nullptr);
      if (std::isfinite(next_cost) && next_cost <= cost) {
        converged = cost - next_cost <= options.relative_tolerance * cost ||
                    step.norm() <= options.relative_tolerance * p.norm();
        p = next;
        cost = calibrated_space_cost(raw, p, &JtJ, &Jtr);
        lambda = std::max(lambda / 10.0, 1e-12);
        stepped = true;
      } else {
        lambda *= 10.0;
      }
    }
    // No step lowers the cost even with heavy damping: a minimum to round-off.
    if (!stepped) converged = true;
  }
  peer.iterations = iteration;
  if (!converged) {
    peer.usable = peer.accepted = false;
    peer.message = "calibrated-space fit: no convergence in " +
                   std::to_string(options.max_iterations) + " iterations";
    return peer;
  }
  peer.calibration = normalised(p.head<3>(), soft_iron_of(p), 1.0);
  peer.message.clear();
  validate(&peer);
  return peer;
}

std::vector<Eigen::Index> motioncal_buffer(const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
                                           int buffer_size, std::uint64_t seed) {
  assert(buffer_size >= 2);
  const Eigen::Index n = raw.cols();
  const Eigen::Index size = std::min<Eigen::Index>(buffer_size, n);
  std::vector<Eigen::Index> buffer(static_cast<std::size_t>(size));
  for (Eigen::Index k = 0; k < size; ++k) buffer[k] = k;
  if (n <= size) return buffer;

  const double kInfinity = std::numeric_limits<double>::infinity();
  // The buffered samples themselves, contiguous: the inner loops read nothing else.
  Eigen::Matrix3Xd points = raw.leftCols(size);
  auto distance2 = [&points](Eigen::Index a, Eigen::Index b) {
    return (points.col(a) - points.col(b)).squaredNorm();
  };
  // Each slot's nearest neighbour: the smallest slot index among the nearest, so that
  // the first minimum over slots is the closest pair's first member and its neighbour
  // the pair's second (the first pair (i, j) in index order).
  std::vector<double> nearest_distance2(buffer.size(), kInfinity);
  std::vector<Eigen::Index> nearest(buffer.size(), -1);
  // Offers b as a's nearest neighbour at squared distance d2.
  auto offer = [&](Eigen::Index a, Eigen::Index b, double d2) {
    if (d2 < nearest_distance2[a] || (d2 == nearest_distance2[a] && b < nearest[a])) {
      nearest_distance2[a] = d2;
      nearest[a] = b;
    }
  };
  auto recompute = [&](Eigen::Index a) {
    nearest_distance2[a] = kInfinity;
    for (Eigen::Index b = 0; b < size; ++b) {
      if (b != a) offer(a, b, distance2(a, b));
    }
  };
  for (Eigen::Index a = 0; a < size; ++a) recompute(a);

  std::mt19937_64 coin(seed);
  std::vector<Eigen::Index> orphans;  // slots whose nearest neighbour was replaced
  for (Eigen::Index sample = size; sample < n; ++sample) {
    const Eigen::Index first = static_cast<Eigen::Index>(
        std::min_element(nearest_distance2.begin(), nearest_distance2.end()) -
        nearest_distance2.begin());
    const Eigen::Index slot = (coin() & 1u) ? first : nearest[first];
    buffer[slot] = sample;
    points.col(slot) = raw.col(sample);
    nearest_distance2[slot] = kInfinity;
    orphans.clear();
    for (Eigen::Index a = 0; a < size; ++a) {
      if (a == slot) continue;
      const double d2 = distance2(a, slot);
      offer(slot, a, d2);
      if (nearest[a] == slot) {
        orphans.push_back(a);
      } else {
        offer(a, slot, d2);
      }
    }
    for (Eigen::Index a : orphans) recompute(a);
  }
  return buffer;
}

PeerFit quadric10_fit(const Eigen::Ref<const Eigen::Matrix3Xd>& samples,
                      double scale_uT) {
  PeerFit peer;
  peer.method = "quadric10";
  if (samples.cols() < 10) {
    peer.message = "fewer than 10 samples for 10 quadric coefficients";
    return peer;
  }
  const Eigen::Vector3d origin = samples.col(0);
  const double scale = 1.0 / scale_uT;
  Matrix10d scatter = Matrix10d::Zero();
  for (Eigen::Index i = 0; i < samples.cols(); ++i) {
    const Eigen::Vector3d q = (samples.col(i) - origin) * scale;
    Vector10d z;
    z << q.x() * q.x(), 2.0 * q.x() * q.y(), 2.0 * q.x() * q.z(), q.y() * q.y(),
        2.0 * q.y() * q.z(), q.z() * q.z(), q.x(), q.y(), q.z(), 1.0;
    scatter.selfadjointView<Eigen::Lower>().rankUpdate(z);
  }
  const Eigen::SelfAdjointEigenSolver<Matrix10d> eigen(
      Matrix10d(scatter.selfadjointView<Eigen::Lower>()));
  Vector10d v = eigen.eigenvectors().col(0);  // eigenvalues ascending
  Eigen::Matrix3d A;
  A << v(0), v(1), v(2), v(1), v(3), v(4), v(2), v(4), v(5);
  if (A.determinant() < 0.0) {
    A = -A;
    v = -v;
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> shape(A, Eigen::EigenvaluesOnly);
  if (!(shape.eigenvalues().minCoeff() > 0.0)) {
    peer.message = "the quadric is not an ellipsoid (A is not positive definite)";
    return peer;
  }
  const Eigen::Vector3d centre = -0.5 * A.ldlt().solve(v.segment<3>(6));
  // (q - c)^T A (q - c) = c^T A c - v9 on the quadric: its squared radius under A.
  const double radius2 = centre.dot(A * centre) - v(9);
  if (!(radius2 > 0.0)) {
    peer.message = "the quadric has no real points (not an ellipsoid)";
    return peer;
  }
  // |sqrt(A) (q - c)| = sqrt(radius2) in scaled units: W_field = sqrt(A) maps raw
  // samples to |h| = sqrt(radius2) / scale.
  peer.calibration =
      normalised(origin + centre / scale, symmetric_sqrt(A), std::sqrt(radius2) / scale);
  validate(&peer);
  return peer;
}

PeerFit motioncal_peer(const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
                       const MotionCalOptions& options) {
  const std::vector<Eigen::Index> kept =
      motioncal_buffer(raw, options.buffer_size, options.seed);
  Eigen::Matrix3Xd buffered(3, static_cast<Eigen::Index>(kept.size()));
  for (std::size_t k = 0; k < kept.size(); ++k) buffered.col(k) = raw.col(kept[k]);
  PeerFit peer = quadric10_fit(buffered, options.scale_uT);
  peer.method = "MotionCal-like";
  return peer;
}

namespace {

// A peer from fit()'s summary: its calibration when it made one (accepted, or refused on
// its quality figures), and its prediction.
PeerFit peer_of(const FitSummary& summary, const char* method) {
  PeerFit peer;
  peer.method = method;
  peer.iterations = summary.iterations;
  const bool filled = summary.ok() || summary.status == FitStatus::kIllConditioned ||
                      summary.status == FitStatus::kHeadingErrorTooLarge;
  if (!summary.ok()) {
    peer.message = std::string(to_string(summary.status)) + ": " + summary.message;
  }
  if (!filled) return peer;
  peer.calibration = summary.calibration;
  std::string why;
  peer.usable = peer.calibration.Validate(&why);
  if (!peer.usable) peer.message += "; invalid calibration: " + why;
  peer.accepted = peer.usable && summary.ok();
  if (summary.status != FitStatus::kIllConditioned) {
    peer.predicted_heading_error_deg = summary.predicted_heading_error_deg;
  }
  return peer;
}

}  // namespace

PeerFit magcal_current_peer(const Eigen::Ref<const Eigen::Matrix3Xd>& raw) {
  return peer_of(fit(raw, FitOptions()), "magcal, magnetometer only");
}

PeerFit magcal_log_peer(const Samples& samples) {
  return peer_of(fit(samples, FitOptions()), "magcal (current)");
}

}  // namespace magcal::test_support
