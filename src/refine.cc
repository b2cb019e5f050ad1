// Geometric refinement. The maths is in docs/likelihood.md.
#include "refine.h"

#include <ceres/ceres.h>
#include <ceres/sphere_manifold.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "ceres_loss.h"
#include "gram_sum.h"
#include "square_root_form.h"

namespace magcal::internal {
namespace {

// Samples per Ceres residual block in the projection form. Large enough that Ceres'
// per-block bookkeeping is negligible (10^6 samples = 1000 blocks), small enough that
// the two evaluation threads get many blocks each.
constexpr Eigen::Index kChunk = 1024;
// Rows per matrix product of J^T J within a block (9 x 128 doubles on the stack,
// GramSum).
constexpr int kRowChunk = 128;
// Ceres tolerances (the function tolerance is in RefineOptions). The ML estimate must be
// converged to well under its standard deviation: near the optimum the cost excess is 0.5
// delta^T H delta with H = J^T J, and the cost is about 0.5 N sigma^2, so a relative cost
// excess epsilon leaves the parameters about sqrt(epsilon N) standard deviations away:
// 0.001 for epsilon = 1e-10 and N = 14326, 0.01 for N = 10^6 (Ceres' default 1e-6 would
// leave 0.12 at N = 14326).
constexpr double kGradientTolerance = 1e-14;
constexpr double kParameterTolerance = 1e-12;

// A chunk of samples as one residual block (square_root_form.h).
class ProjectionCost final : public ceres::CostFunction {
 public:
  ProjectionCost(const Eigen::Ref<const Eigen::Matrix3Xd>* raw, Eigen::Index begin,
                 Eigen::Index end, Model model, const ceres::LossFunction* loss,
                 const Eigen::VectorXd* weights)
      : raw_(raw),
        begin_(begin),
        end_(end),
        model_(model),
        loss_(loss),
        weights_(weights),
        multipliers_(static_cast<std::size_t>(end - begin),
                     std::numeric_limits<double>::quiet_NaN()) {
    set_num_residuals(parameter_count(model) + 1);
    mutable_parameter_block_sizes()->push_back(parameter_count(model));
  }

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const int p = parameter_count(model_);
    const Ellipsoid ellipsoid = from_parameters(model_, parameters[0]);
    const EllipsoidProjector projector(ellipsoid);
    if (!projector.valid()) return false;  // Ceres rejects the step and shrinks it
    const bool want_jacobian = jacobians != nullptr && jacobians[0] != nullptr;
    GramSum<9, kRowChunk> jtj;
    Eigen::Matrix<double, 9, 1> jtr = Eigen::Matrix<double, 9, 1>::Zero();
    Eigen::Matrix<double, 9, 1> row = Eigen::Matrix<double, 9, 1>::Zero();
    double rtr = 0.0;
    for (Eigen::Index i = begin_; i < end_; ++i) {
      const double weight = weights_ != nullptr ? (*weights_)(i) : 1.0;
      if (!(weight > 0.0)) continue;
      const ClosestPoint point = projector.project(
          (*raw_).col(i), &multipliers_[static_cast<std::size_t>(i - begin_)]);
      double r, scale;
      robustify(loss_, point.signed_distance, &r, &scale);
      if (weight != 1.0) {
        // sqrt(w) on the residual and its derivative: the block's cost is w rho(d^2).
        const double root = std::sqrt(weight);
        r *= root;
        scale *= root;
      }
      rtr += r * r;
      if (want_jacobian) {
        distance_jacobian(model_, point, row.data());
        row.head(p) *= scale;
        jtj.add(row);
        jtr += r * row;
      }
    }
    if (!std::isfinite(rtr)) return false;
    if (!want_jacobian)
      return square_root_form(Eigen::MatrixXd(), Eigen::VectorXd::Zero(p), rtr, residuals,
                              nullptr);
    return square_root_form(jtj.gram().topLeftCorner(p, p), jtr.head(p), rtr, residuals,
                            jacobians[0]);
  }

 private:
  const Eigen::Ref<const Eigen::Matrix3Xd>* raw_;
  Eigen::Index begin_, end_;
  Model model_;
  const ceres::LossFunction* loss_;
  const Eigen::VectorXd* weights_;
  // Each sample's Lagrange multiplier from the last evaluation, the next one's start (NaN
  // before the first). Ceres evaluates one block on one thread at a time.
  mutable std::vector<double> multipliers_;
};

// Reference form: residual m - (b + M u) with u on the unit sphere.
template <Model kModel>
struct LatentResidual {
  explicit LatentResidual(const Eigen::Vector3d& raw) : raw(raw) {}

  template <typename T>
  bool operator()(const T* parameters, const T* direction, T* residual) const {
    const Eigen::Matrix<T, 3, 3> m = shape_from_parameters(kModel, parameters);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> u(direction);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> b(parameters);
    Eigen::Map<Eigen::Matrix<T, 3, 1>> r(residual);
    r = raw.cast<T>() - (b + m * u);
    return true;
  }

  static ceres::CostFunction* Create(const Eigen::Vector3d& raw) {
    return new ceres::AutoDiffCostFunction<LatentResidual, 3, parameter_count(kModel), 3>(
        new LatentResidual(raw));
  }

  Eigen::Vector3d raw;
};

ceres::CostFunction* make_latent_residual(Model model, const Eigen::Vector3d& raw) {
  switch (model) {
    case Model::kSphere:
      return LatentResidual<Model::kSphere>::Create(raw);
    case Model::kDiagonal:
      return LatentResidual<Model::kDiagonal>::Create(raw);
    default:
      return LatentResidual<Model::kSymmetric>::Create(raw);
  }
}

bool valid_model(Model model) {
  return model == Model::kSphere || model == Model::kDiagonal ||
         model == Model::kSymmetric;
}

RefineResult finish(const ceres::Solver::Summary& summary, Model model,
                    const Eigen::VectorXd& parameters, bool verbose) {
  RefineResult result;
  result.iterations = static_cast<int>(summary.iterations.size()) - 1;
  result.termination = ceres::TerminationTypeToString(summary.termination_type);
  result.report = verbose ? summary.FullReport() : summary.BriefReport();
  result.final_cost = summary.final_cost;
  result.ellipsoid = from_parameters(model, parameters.data());
  // NO_CONVERGENCE is the iteration cap: the estimate is not the maximum-likelihood
  // one, so neither it nor the covariance computed at it may be reported.
  if (summary.termination_type == ceres::NO_CONVERGENCE) {
    const std::size_t iterations = summary.iterations.size() - 1;
    result.message =
        "the refinement did not converge within " + std::to_string(iterations) +
        (iterations == 1 ? " iteration (" : " iterations (") + summary.message +
        "): the samples may not lie on one ellipsoid (did the field change during the "
        "log?)";
    return result;
  }
  if (summary.termination_type != ceres::CONVERGENCE) {
    result.message = "the refinement failed: " + summary.message;
    return result;
  }
  if (!parameters.allFinite() || !EllipsoidProjector(result.ellipsoid).valid()) {
    result.message = "the refinement produced an invalid ellipsoid";
    return result;
  }
  result.success = true;
  return result;
}

ceres::Solver::Options solver_options(const RefineOptions& options) {
  ceres::Solver::Options solver;
  solver.max_num_iterations = options.max_iterations;
  solver.num_threads = std::max(1, options.num_threads);
  solver.function_tolerance = options.function_tolerance;
  solver.gradient_tolerance = kGradientTolerance;
  solver.parameter_tolerance = kParameterTolerance;
  solver.logging_type = ceres::SILENT;
  solver.minimizer_progress_to_stdout = false;
  return solver;
}

}  // namespace

RefineResult refine(const Eigen::Ref<const Eigen::Matrix3Xd>& raw, const Ellipsoid& start,
                    const RefineOptions& options) {
  RefineResult result;
  if (!valid_model(options.model)) {
    result.message = "refine: model must be sphere, diagonal or symmetric";
    return result;
  }
  if (options.loss != Loss::kNone && !(options.loss_scale > 0.0)) {
    result.message = "refine: the robust loss needs a positive scale";
    return result;
  }
  if (!EllipsoidProjector(start).valid()) {
    result.message = "refine: the starting ellipsoid is not valid";
    return result;
  }
  if (options.weights != nullptr &&
      (options.weights->size() != raw.cols() || !options.weights->allFinite() ||
       (options.weights->array() < 0.0).any())) {
    result.message = "refine: the weights must be N finite numbers >= 0";
    return result;
  }
  const std::unique_ptr<ceres::LossFunction> loss =
      make_loss(options.loss, options.loss_scale);
  Eigen::VectorXd parameters = to_parameters(options.model, start);
  ceres::Problem::Options problem_options;
  problem_options.cost_function_ownership = ceres::TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  for (Eigen::Index begin = 0; begin < raw.cols(); begin += kChunk) {
    const Eigen::Index end = std::min<Eigen::Index>(raw.cols(), begin + kChunk);
    problem.AddResidualBlock(
        new ProjectionCost(&raw, begin, end, options.model, loss.get(), options.weights),
        nullptr, parameters.data());
  }
  ceres::Solver::Options solver = solver_options(options);
  // 4 to 9 parameters: the normal equations are tiny and dense.
  solver.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
  ceres::Solver::Summary summary;
  ceres::Solve(solver, &problem, &summary);
  return finish(summary, options.model, parameters, options.verbose);
}

RefineResult refine_latent(const Eigen::Ref<const Eigen::Matrix3Xd>& raw,
                           const Ellipsoid& start, const RefineOptions& options) {
  RefineResult result;
  if (!valid_model(options.model)) {
    result.message = "refine_latent: model must be sphere, diagonal or symmetric";
    return result;
  }
  Eigen::Matrix3Xd directions;
  if (!project_all(raw, start, nullptr, &directions)) {
    result.message = "refine_latent: the starting ellipsoid is not valid";
    return result;
  }
  const std::unique_ptr<ceres::LossFunction> loss =
      make_loss(options.loss, options.loss_scale);
  Eigen::VectorXd parameters = to_parameters(options.model, start);
  ceres::Problem::Options problem_options;
  problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  problem_options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  ceres::SphereManifold<3> sphere;
  auto* ordering = new ceres::ParameterBlockOrdering;
  for (Eigen::Index i = 0; i < raw.cols(); ++i) {
    double* u = directions.col(i).data();
    problem.AddResidualBlock(make_latent_residual(options.model, raw.col(i)), loss.get(),
                             parameters.data(), u);
    problem.SetManifold(u, &sphere);
    ordering->AddElementToGroup(u, 0);
  }
  ordering->AddElementToGroup(parameters.data(), 1);
  ceres::Solver::Options solver = solver_options(options);
  // Eliminate the directions (2x2 per sample) first.
  solver.linear_solver_type = ceres::DENSE_SCHUR;
  solver.linear_solver_ordering.reset(ordering);
  ceres::Solver::Summary summary;
  ceres::Solve(solver, &problem, &summary);
  return finish(summary, options.model, parameters, options.verbose);
}

}  // namespace magcal::internal
