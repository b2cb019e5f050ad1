// The chunked residual blocks of the joint fit. The residuals: gravity_residuals.h; the
// compression of a chunk's rows: square_root_form.h.
#include "gravity_fit_cost.h"

#include <algorithm>
#include <cmath>

#include "square_root_form.h"

namespace magcal::internal {
namespace {

// Samples per residual block: Ceres' per-block bookkeeping negligible, and still
// several blocks for the evaluation threads at a few thousand samples.
constexpr Eigen::Index kChunk = 1024;

// The chain from the gradient in h = W (m - b) (and W's explicit use) to b and W.
void chain_to_offset_and_shape(const Eigen::Matrix3d& w, const Eigen::Vector3d& v,
                               const Eigen::Vector3d& g_h, const Vector6d& g_w_explicit,
                               AmbientRow* gradient) {
  gradient->segment<3>(0) = -w * g_h;
  gradient->segment<6>(3) = symmetric_gradient(g_h, v) + g_w_explicit;
}

// Ceres' Corrector for a one-row residual block: the scalings of the residual and of
// its Jacobian row, and the cost term rho(r^2).
double correct(const ceres::LossFunction* loss, double r, double* residual_scale,
               double* jacobian_scale) {
  if (loss == nullptr) {
    *residual_scale = *jacobian_scale = 1.0;
    return r * r;
  }
  const double square = r * r;
  double rho[3];
  loss->Evaluate(square, rho);
  const double root = std::sqrt(rho[1]);
  if (square == 0.0 || rho[2] <= 0.0) {
    *residual_scale = *jacobian_scale = root;
    return rho[0];
  }
  const double alpha = 1.0 - std::sqrt(1.0 + 2.0 * square * rho[2] / rho[1]);
  *residual_scale = root / (1.0 - alpha);
  *jacobian_scale = root * (1.0 - alpha);
  return rho[0];
}

// A chunk as one residual block of kAmbientParameters + 1 rows (square_root_form.h).
// With a robust loss e is clamped at 0 where the corrected rows explain more than the
// cost (then the block's cost reads high).
class ChunkCost final : public ceres::CostFunction {
 public:
  ChunkCost(const GravityCostInput* input, Eigen::Index begin, Eigen::Index end)
      : input_(input), begin_(begin), end_(end) {
    set_num_residuals(kAmbientParameters + 1);
    *mutable_parameter_block_sizes() = {3, 6, 4, 1};
  }

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    Parameters p;
    p.offset = Eigen::Map<const Eigen::Vector3d>(parameters[0]);
    p.upper = Eigen::Map<const Vector6d>(parameters[1]);
    std::copy(parameters[2], parameters[2] + 4, p.rotation);
    p.dip = parameters[3][0];
    const bool want_jacobian =
        jacobians != nullptr && std::any_of(jacobians, jacobians + 4,
                                            [](const double* j) { return j != nullptr; });
    AmbientMatrix jtj;
    AmbientRow jtr;
    double cost = 0.0;
    if (!accumulate_normal_equations(*input_, begin_, end_, p,
                                     want_jacobian ? &jtj : nullptr,
                                     want_jacobian ? &jtr : nullptr, &cost))
      return false;
    constexpr int kP = kAmbientParameters;
    if (!want_jacobian) {
      return square_root_form(AmbientMatrix(), AmbientRow::Zero(), cost, residuals,
                              nullptr);
    }
    Eigen::Matrix<double, kP + 1, kP, Eigen::RowMajor> jacobian;
    if (!square_root_form(jtj, jtr, cost, residuals, jacobian.data())) return false;
    constexpr int kSizes[4] = {3, 6, 4, 1};
    split_jacobian(jacobian, kSizes, jacobians);
    return true;
  }

 private:
  const GravityCostInput* input_;
  Eigen::Index begin_, end_;
};

}  // namespace

Vector6d symmetric_gradient(const Eigen::Vector3d& a, const Eigen::Vector3d& c) {
  Vector6d g;
  g << a(0) * c(0), a(0) * c(1) + a(1) * c(0), a(0) * c(2) + a(2) * c(0), a(1) * c(1),
      a(1) * c(2) + a(2) * c(1), a(2) * c(2);
  return g;
}

RowParameters::RowParameters(const Parameters& p)
    : offset(p.offset),
      soft_iron(p.soft_iron()),
      alignment(p.alignment()),
      sin_dip(std::sin(p.dip)),
      cos_dip(std::cos(p.dip)),
      plus_jacobian(quaternion_plus_jacobian(p.rotation)) {}

double magnitude_row(const Eigen::Vector3d& raw, double target, double sigma_m,
                     double weight_root, const RowParameters& p, AmbientRow* gradient) {
  const Eigen::Matrix3d& w = p.soft_iron;
  const Eigen::Vector3d v = raw - p.offset;
  const Eigen::Vector3d h = w * v;
  const Eigen::Vector3d u = w * h;
  const double n = h.norm();
  const double g = u.norm();
  // r = weight_root (n - target) n / (sigma_m g): (|h| - target) / (sigma_m |W h^|).
  const double scale = weight_root / sigma_m;
  const double r = scale * (n - target) * n / g;
  const double by_n = scale * (2.0 * n - target) / g;
  const double by_g = -scale * (n - target) * n / (g * g);
  const Eigen::Vector3d g_h = by_n * h / n + by_g * (w * u) / g;
  chain_to_offset_and_shape(w, v, g_h, (by_g / g) * symmetric_gradient(u, h), gradient);
  gradient->tail<5>().setZero();
  return r;
}

double dip_row(const Eigen::Vector3d& raw, const Eigen::Vector3d& down, double sigma_m,
               double sigma_down, double weight_root, double dip_target,
               const RowParameters& p, AmbientRow* gradient) {
  const Eigen::Matrix3d& w = p.soft_iron;
  const Eigen::Matrix3d& rotation = p.alignment;
  const Eigen::Vector3d v = raw - p.offset;
  const Eigen::Vector3d h = w * v;
  const double n = h.norm();
  const Eigen::Vector3d unit = h / n;
  const Eigen::Vector3d down_mag = rotation.transpose() * down;  // R^T down
  const double c = unit.dot(down_mag);
  const Eigen::Vector3d across = down_mag - c * unit;  // P_h down
  const Eigen::Vector3d q = w * across;
  const Eigen::Vector3d wq = w * q;
  const Eigen::Vector3d wq_across = wq - wq.dot(unit) * unit;  // P_h W q
  const double sm2 = sigma_m * sigma_m;
  const double sd2 = sigma_down * sigma_down;
  const double big_q = q.squaredNorm();
  const double variance = sm2 * big_q / (n * n) + sd2 * (1.0 - c * c);
  const double sigma = std::sqrt(variance);
  const double e = c - dip_target * p.sin_dip;
  const double r = weight_root * e / sigma;
  // dr = weight_root (dc / sigma - e dV / (2 sigma^3))
  //      - weight_root dip_target cos(dip) / sigma ddip.
  const double k = weight_root * e / (2.0 * variance * sigma);
  const Eigen::Vector3d dc_dh = across / n;
  const Eigen::Vector3d dq_dh = 2.0 * (-wq.dot(unit) * across / n - c * wq_across / n);
  const Eigen::Vector3d dv_dh = sm2 / (n * n) * dq_dh -
                                2.0 * sm2 * big_q / (n * n * n) * unit -
                                2.0 * sd2 * c * dc_dh;
  const Eigen::Vector3d dv_dd = sm2 / (n * n) * 2.0 * wq_across - 2.0 * sd2 * c * unit;
  const Eigen::Vector3d g_h = weight_root / sigma * dc_dh - k * dv_dh;
  const Eigen::Vector3d g_d = weight_root / sigma * unit - k * dv_dd;
  const Vector6d g_w = -k * sm2 / (n * n) * 2.0 * symmetric_gradient(q, across);
  chain_to_offset_and_shape(w, v, g_h, g_w, gradient);
  // R (x (+) delta) = exp([2 delta]x) R: d down_mag = -2 R^T (delta x down).
  const Eigen::Vector3d tangent = 2.0 * (rotation * g_d).cross(down);
  gradient->segment<4>(9) = p.plus_jacobian * tangent;
  (*gradient)(13) = -weight_root * dip_target * p.cos_dip / sigma;
  return r;
}

Eigen::Matrix<double, 4, 3> quaternion_plus_jacobian(const double* q) {
  Eigen::Matrix<double, 4, 3> j;
  j << -q[1], -q[2], -q[3], q[0], q[3], -q[2], -q[3], q[0], q[1], q[2], -q[1], q[0];
  return j;
}

bool accumulate_normal_equations(const GravityCostInput& input, Eigen::Index begin,
                                 Eigen::Index end, const Parameters& parameters,
                                 AmbientMatrix* jtj, AmbientRow* jtr, double* cost) {
  const bool want_jacobian = jtr != nullptr;
  const RowParameters p(parameters);
  const auto& index = *input.static_index;
  const auto first = std::lower_bound(index.begin(), index.end(), begin);
  const auto last = std::lower_bound(index.begin(), index.end(), end);
  // The corrected rows side by side, for one product J^T J.
  Eigen::Matrix<double, kAmbientParameters, Eigen::Dynamic> rows;
  if (want_jacobian) {
    rows.resize(kAmbientParameters, (end - begin) + (last - first));
    jtr->setZero();
  }
  Eigen::Index count = 0;
  *cost = 0.0;
  AmbientRow row;
  auto add = [&](double r) {
    double residual_scale, jacobian_scale;
    *cost += correct(input.loss, r, &residual_scale, &jacobian_scale);
    if (!want_jacobian) return;
    rows.col(count) = jacobian_scale * row;
    *jtr += (residual_scale * r) * rows.col(count);
    ++count;
  };
  const auto& raw = *input.raw;
  const auto& weights = *input.weights;
  for (Eigen::Index i = begin; i < end; ++i) {
    if (!(weights(i) > 0.0)) continue;
    add(magnitude_row(raw.col(i), (*input.magnitude_target)(i), input.sigma_m,
                      std::sqrt(weights(i)), p, &row));
  }
  for (auto it = first; it != last; ++it) {
    const auto k = static_cast<Eigen::Index>(it - index.begin());
    const Eigen::Index i = *it;
    if (!(weights(i) > 0.0)) continue;
    add(dip_row(raw.col(i), input.down->col(k), input.sigma_m,
                input.sigma_a / (*input.accel_norm)[static_cast<std::size_t>(k)],
                std::sqrt(weights(i)), (*input.dip_target)(k), p, &row));
  }
  if (jtj != nullptr) {
    const auto used = rows.leftCols(count);
    jtj->noalias() = used * used.transpose();
  }
  return std::isfinite(*cost) && (!want_jacobian || jtr->allFinite()) &&
         (jtj == nullptr || jtj->allFinite());
}

bool block_score_outer(const GravityCostInput& input, const Parameters& p, int blocks,
                       AmbientMatrix* outer) {
  const Eigen::Index samples = input.raw->cols();
  outer->setZero();
  AmbientRow jtr;
  double cost = 0.0;
  for (int b = 0; b < blocks; ++b) {
    const Eigen::Index begin = samples * b / blocks;
    const Eigen::Index end = samples * (b + 1) / blocks;
    if (!accumulate_normal_equations(input, begin, end, p, nullptr, &jtr, &cost))
      return false;
    outer->noalias() += jtr * jtr.transpose();
  }
  return outer->allFinite();
}

void add_chunked_residuals(const GravityCostInput& input, Parameters* p,
                           ceres::Problem* problem) {
  const Eigen::Index samples = input.raw->cols();
  for (Eigen::Index begin = 0; begin < samples; begin += kChunk) {
    const Eigen::Index end = std::min(samples, begin + kChunk);
    problem->AddResidualBlock(new ChunkCost(&input, begin, end), nullptr,
                              p->offset.data(), p->upper.data(), p->rotation, &p->dip);
  }
}

}  // namespace magcal::internal
