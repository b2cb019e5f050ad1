// The gyroscope-aided fit's rows and chunked residual blocks (gyro_fit_cost.h).
#include "gyro_fit_cost.h"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <memory>

#include "gram_sum.h"
#include "gravity_fit_cost.h"
#include "square_root_form.h"

namespace magcal::internal {
namespace {

// Samples per residual block (as gravity_fit_cost.cc), and rows per product of J^T J.
constexpr Eigen::Index kChunk = 1024;
// Pairs per residual block when the magnitude rows are the quadratic. Each block costs
// a 13 x 13 eigendecomposition per evaluation (square_root_form.h), so its pairs are
// counted, not its samples: 1024 samples hold ~200 pairs of a 14,326-sample log and 3
// of a 10^6-sample one (max_pairs over all). 256: the eigendecomposition a tenth of the
// rows' time, and 3000 pairs still a dozen blocks to share among the threads.
constexpr std::size_t kPairChunk = 256;
constexpr int kRowChunk = 128;
using GyroGram = GramSum<kGyroParameters, kRowChunk>;

Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d s;
  s << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return s;
}

// Exp of a rotation vector by Rodrigues' formula,
//   Exp(v) = cos(t) I + (sin(t) / t) [v]x + ((1 - cos(t)) / t^2) v v^T,   t = |v|.
// The rows take three per pair per evaluation, nearly all at small angles (|w~ delta|
// a few hundredths of a radian, |J d| less): below 0.1 rad the two ratios come from
// their Taylor series to t^8, whose next terms (t^10 / 11! and t^10 / 12!) are below
// 3e-18, round-off, without the sincos and the divisions (the coefficients are
// constants, so the polynomials are multiplications alone).
Eigen::Matrix3d exp_rotation(const Eigen::Vector3d& v) {
  const double t2 = v.squaredNorm();
  double sinc, versine;  // sin(t) / t and (1 - cos(t)) / t^2
  if (t2 < 0.01) {
    constexpr double s1 = -1.0 / 6, s2 = 1.0 / 120, s3 = -1.0 / 5040, s4 = 1.0 / 362880;
    constexpr double c1 = -1.0 / 24, c2 = 1.0 / 720, c3 = -1.0 / 40320,
                     c4 = 1.0 / 3628800;
    sinc = 1.0 + t2 * (s1 + t2 * (s2 + t2 * (s3 + t2 * s4)));
    versine = 0.5 + t2 * (c1 + t2 * (c2 + t2 * (c3 + t2 * c4)));
  } else {
    const double t = std::sqrt(t2);
    sinc = std::sin(t) / t;
    versine = (1.0 - std::cos(t)) / t2;
  }
  // Written out: Eigen's expression of the sum of the three matrices takes twice as long.
  const double c = 1.0 - versine * t2;
  const Eigen::Vector3d s = sinc * v, b = versine * v;
  const double xy = b.x() * v.y(), xz = b.x() * v.z(), yz = b.y() * v.z();
  Eigen::Matrix3d out;
  out << c + b.x() * v.x(), xy - s.z(), xz + s.y(),  //
      xy + s.z(), c + b.y() * v.y(), yz - s.x(),     //
      xz - s.y(), yz + s.x(), c + b.z() * v.z();
  return out;
}

// The columns E_k x for W's upper-triangle basis matrices E_k (xx xy xz yy yz zz).
Eigen::Matrix<double, 3, 6> basis_times(const Eigen::Vector3d& x) {
  Eigen::Matrix<double, 3, 6> out;
  out << x(0), x(1), x(2), 0.0, 0.0, 0.0,  //
      0.0, x(0), 0.0, x(1), x(2), 0.0,     //
      0.0, 0.0, x(0), 0.0, x(1), x(2);
  return out;
}

// The parameters as gravity_fit_cost.h's magnitude_row reads them (no rotation, no dip).
RowParameters magnitude_parameters(const GyroParameters& p) {
  Parameters q;
  q.offset = p.offset;
  q.upper = p.upper;
  return RowParameters(q);
}

// Adds a scaled row r (gradient g) robustified to the sums.
void add_row(const ceres::LossFunction* loss, double r, const GyroRow& g, GyroGram* jtj,
             GyroRow* jtr, double* cost) {
  double residual, scale;
  robustify(loss, r, &residual, &scale);
  *cost += residual * residual;
  if (jtj == nullptr && jtr == nullptr) return;
  const GyroRow row = scale * g;
  if (jtj != nullptr) jtj->add(row, residual);
  if (jtr != nullptr && jtj == nullptr) *jtr += residual * row;
}

// The chunk of samples [begin, end) and its pairs as one block of 14 rows.
class GyroChunkCost final : public ceres::CostFunction {
 public:
  GyroChunkCost(const GyroCostInput* input, Eigen::Index begin, Eigen::Index end,
                std::size_t pair_begin, std::size_t pair_end)
      : input_(input),
        begin_(begin),
        end_(end),
        pair_begin_(pair_begin),
        pair_end_(pair_end) {
    set_num_residuals(kGyroParameters + 1);
    *mutable_parameter_block_sizes() = {3, 6, 1, 3};
  }

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    GyroParameters p;
    p.offset = Eigen::Map<const Eigen::Vector3d>(parameters[0]);
    p.upper = Eigen::Map<const Eigen::Matrix<double, 6, 1>>(parameters[1]);
    p.delay = parameters[2][0];
    p.bias = Eigen::Map<const Eigen::Vector3d>(parameters[3]);
    const bool want_jacobian =
        jacobians != nullptr && std::any_of(jacobians, jacobians + 4,
                                            [](const double* j) { return j != nullptr; });
    GyroMatrix jtj;
    GyroRow jtr;
    double cost = 0.0;
    if (!accumulate_gyro_normal_equations(*input_, begin_, end_, pair_begin_, pair_end_,
                                          p, want_jacobian ? &jtj : nullptr,
                                          want_jacobian ? &jtr : nullptr, &cost))
      return false;
    constexpr int kP = kGyroParameters;
    if (!want_jacobian) {
      return square_root_form(GyroMatrix(), GyroRow::Zero(), cost, residuals, nullptr);
    }
    Eigen::Matrix<double, kP + 1, kP, Eigen::RowMajor> jacobian;
    if (!square_root_form(jtj, jtr, cost, residuals, jacobian.data())) return false;
    constexpr int kSizes[4] = {3, 6, 1, 3};
    split_jacobian(jacobian, kSizes, jacobians);
    return true;
  }

 private:
  const GyroCostInput* input_;
  Eigen::Index begin_, end_;
  std::size_t pair_begin_, pair_end_;
};

// The magnitude quadratic over sigma_m^2 as 9 linear rows: with hessian = V L V^T,
// r = (L^1/2 V^T D + L^-1/2 V^T gradient) / sigma_m, so |r|^2 is the quadratic less a
// constant (directions without information dropped).
class QuadraticCost final : public ceres::SizedCostFunction<9, 3, 6> {
 public:
  QuadraticCost(const MagnitudeQuadratic& q, double sigma_m) : theta0_(q.theta0) {
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 9, 9>> eigen(q.hessian);
    const Eigen::Matrix<double, 9, 1> values = eigen.eigenvalues().cwiseMax(0.0);
    const double floor = 1e-14 * values.maxCoeff();
    root_.setZero();
    shift_.setZero();
    for (int k = 0; k < 9; ++k) {
      if (values(k) <= floor) continue;
      const double root = std::sqrt(values(k));
      root_.row(k) = root / sigma_m * eigen.eigenvectors().col(k).transpose();
      shift_(k) = eigen.eigenvectors().col(k).dot(q.gradient) / (root * sigma_m);
    }
  }

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    Eigen::Matrix<double, 9, 1> d;
    d << Eigen::Map<const Eigen::Vector3d>(parameters[0]),
        Eigen::Map<const Eigen::Matrix<double, 6, 1>>(parameters[1]);
    Eigen::Map<Eigen::Matrix<double, 9, 1>> out(residuals);
    out = root_ * (d - theta0_) + shift_;
    if (jacobians != nullptr) {
      using Rows = Eigen::Matrix<double, 9, Eigen::Dynamic, Eigen::RowMajor>;
      if (jacobians[0] != nullptr)
        Eigen::Map<Rows>(jacobians[0], 9, 3) = root_.leftCols<3>();
      if (jacobians[1] != nullptr)
        Eigen::Map<Rows>(jacobians[1], 9, 6) = root_.rightCols<6>();
    }
    return true;
  }

 private:
  Eigen::Matrix<double, 9, 1> theta0_;
  Eigen::Matrix<double, 9, 9> root_;
  Eigen::Matrix<double, 9, 1> shift_;
};

// The first pair whose first sample is at or after `sample`.
std::size_t first_pair_from(const std::vector<GyroPair>& pairs, Eigen::Index sample) {
  return static_cast<std::size_t>(
      std::lower_bound(pairs.begin(), pairs.end(), sample,
                       [](const GyroPair& pair, Eigen::Index s) { return pair.i < s; }) -
      pairs.begin());
}

}  // namespace

Eigen::Matrix3d GyroParameters::soft_iron() const {
  Eigen::Matrix3d w;
  w << upper(0), upper(1), upper(2), upper(1), upper(3), upper(4), upper(2), upper(4),
      upper(5);
  return w;
}

GyroRow GyroParameters::vector() const {
  GyroRow v;
  v << offset, upper, delay, bias;
  return v;
}

Eigen::Vector3d rotation_rows(const GyroCostInput& input, const GyroPair& pair,
                              const GyroParameters& p,
                              Eigen::Matrix<double, 3, kGyroParameters>* jacobian) {
  const Eigen::Matrix3d w = p.soft_iron();
  const Eigen::Vector3d xi = input.raw->col(pair.i) - p.offset;
  const Eigen::Vector3d xj = input.raw->col(pair.j) - p.offset;
  const Eigen::Vector3d rate_i = input.gyro->col(pair.i) - p.bias;
  const Eigen::Vector3d rate_j = input.gyro->col(pair.j) - p.bias;
  const Eigen::Matrix3d ei = exp_rotation(rate_i * p.delay);
  const Eigen::Matrix3d ej = exp_rotation(-rate_j * p.delay);
  const Eigen::Matrix3d a =
      exp_rotation(pair.bias_jacobian * (p.bias - input.beta0)) * pair.turn;
  const Eigen::Vector3d vi = w * xi;
  const Eigen::Vector3d e = ei * vi;
  const Eigen::Vector3d qv = ej * (a * e);
  const double scale = 1.0 / input.sigma_r;
  if (jacobian != nullptr) {
    const Eigen::Matrix3d ea = ej * a;
    const Eigen::Matrix3d q = ea * ei;
    jacobian->block<3, 3>(0, 0) = scale * (q * w - w);
    jacobian->block<3, 6>(0, 3) = scale * (basis_times(xj) - q * basis_times(xi));
    jacobian->col(9) = scale * (rate_j.cross(qv) - ea * rate_i.cross(e));
    // d qv / d beta = ej [u]x J - delta ea [e]x + delta [qv]x, u = a e; with
    // R [x]x = [R x]x R for a rotation R, [qv]x (ej J + delta (I - ea)).
    Eigen::Matrix3d by_bias = ej * pair.bias_jacobian - p.delay * ea;
    by_bias.diagonal().array() += p.delay;
    jacobian->block<3, 3>(0, 10) = scale * skew(qv) * by_bias;
  }
  return scale * (w * xj - qv);
}

bool accumulate_gyro_normal_equations(const GyroCostInput& input, Eigen::Index begin,
                                      Eigen::Index end, std::size_t pair_begin,
                                      std::size_t pair_end, const GyroParameters& p,
                                      GyroMatrix* jtj, GyroRow* jtr, double* cost) {
  const RowParameters magnitude = magnitude_parameters(p);
  std::unique_ptr<GyroGram> gram;
  if (jtj != nullptr) gram = std::make_unique<GyroGram>();
  if (jtr != nullptr) jtr->setZero();
  *cost = 0.0;
  AmbientRow ambient;
  GyroRow g = GyroRow::Zero();
  for (Eigen::Index i = begin; i < end; ++i) {
    const double weight = (*input.weights)(i);
    if (!(weight > 0.0)) continue;
    const double r = magnitude_row(input.raw->col(i), 1.0, input.sigma_m,
                                   std::sqrt(weight), magnitude, &ambient);
    g.head<9>() = ambient.head<9>();
    add_row(input.loss, r, g, gram.get(), jtr, cost);
  }
  Eigen::Matrix<double, 3, kGyroParameters> rows;
  for (std::size_t k = pair_begin; k < pair_end; ++k) {
    const GyroPair& pair = (*input.pairs)[k];
    const double root = std::sqrt(pair.weight);
    Eigen::Vector3d r = root * rotation_rows(input, pair, p, &rows);
    rows *= root;
    for (int c = 0; c < 3; ++c)
      add_row(input.loss, r(c), rows.row(c).transpose(), gram.get(), jtr, cost);
  }
  if (gram != nullptr) {
    *jtj = gram->gram();
    if (jtr != nullptr) *jtr = gram->rhs();
  }
  return std::isfinite(*cost) && (jtj == nullptr || jtj->allFinite()) &&
         (jtr == nullptr || jtr->allFinite());
}

bool gyro_sandwich_terms(const GyroCostInput& input, const GyroParameters& p, int blocks,
                         GyroMatrix* information, GyroMatrix* outer) {
  const Eigen::Index n = input.raw->cols();
  information->setZero();
  outer->setZero();
  for (int b = 0; b < blocks; ++b) {
    const Eigen::Index begin = n * b / blocks;
    const Eigen::Index end = n * (b + 1) / blocks;
    GyroMatrix jtj;
    GyroRow score;
    double cost = 0.0;
    if (!accumulate_gyro_normal_equations(
            input, begin, end, first_pair_from(*input.pairs, begin),
            first_pair_from(*input.pairs, end), p, &jtj, &score, &cost))
      return false;
    *information += jtj;
    *outer += score * score.transpose();
  }
  return true;
}

MagnitudeQuadratic magnitude_quadratic(const GyroCostInput& input,
                                       const GyroParameters& p) {
  const RowParameters magnitude = magnitude_parameters(p);
  GramSum<9, kRowChunk> gram;
  AmbientRow ambient;
  MagnitudeQuadratic q;
  q.theta0 = p.vector().head<9>();
  for (Eigen::Index i = 0; i < input.raw->cols(); ++i) {
    const double weight = (*input.weights)(i);
    if (!(weight > 0.0)) continue;
    const double r = magnitude_row(input.raw->col(i), 1.0, 1.0, std::sqrt(weight),
                                   magnitude, &ambient);
    gram.add(ambient.head<9>(), r);
    q.cost0 += r * r;
  }
  q.hessian = gram.gram();
  q.gradient = gram.rhs();
  return q;
}

void add_gyro_residuals(const GyroCostInput& input, GyroParameters* p,
                        ceres::Problem* problem) {
  if (input.quadratic != nullptr) {
    const std::size_t pairs = input.pairs->size();
    for (std::size_t begin = 0; begin < pairs; begin += kPairChunk) {
      problem->AddResidualBlock(
          new GyroChunkCost(&input, 0, 0, begin, std::min(pairs, begin + kPairChunk)),
          nullptr, p->offset.data(), p->upper.data(), &p->delay, p->bias.data());
    }
    problem->AddResidualBlock(new QuadraticCost(*input.quadratic, input.sigma_m), nullptr,
                              p->offset.data(), p->upper.data());
    return;
  }
  const Eigen::Index n = input.raw->cols();
  for (Eigen::Index begin = 0; begin < n; begin += kChunk) {
    const Eigen::Index end = std::min(n, begin + kChunk);
    problem->AddResidualBlock(
        new GyroChunkCost(&input, begin, end, first_pair_from(*input.pairs, begin),
                          first_pair_from(*input.pairs, end)),
        nullptr, p->offset.data(), p->upper.data(), &p->delay, p->bias.data());
  }
}

}  // namespace magcal::internal
