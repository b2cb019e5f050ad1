// solver_logging.h: Ceres' glog lines from a struggling solve, and the switch that keeps
// them off stderr. The library leaves glog alone unless asked.
#include "magcal/solver_logging.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <string>

#include "magcal/fit.h"

namespace magcal {
namespace {

// Ten samples within a few degrees of +Z (a 2-degree cap of a 50 uT field, noise 0.3):
// with the sphere model and the Cauchy loss, Levenberg-Marquardt meets steps whose
// normal equations cannot be factorised, and Ceres says so through glog ("Linear
// solver failure. Failed to compute a step: ... Cholesky factorization"). The fit is
// refused, as it should be.
Eigen::Matrix3Xd StrugglingSamples() {
  Eigen::Matrix3Xd raw(3, 10);
  raw << -0.202553033, -0.174683907, 0.85694413, 0.184028085, 0.119917804, -0.98061428,
      1.30175713, -1.51255283, -0.260231932, -4.40758265,  //
      -0.597729194, -0.00952432519, -0.313260255, -0.928566552, -0.838734293, 1.68164491,
      1.10290506, -0.547465229, 0.663134985, -2.25985509,  //
      50.001117, 50.0660716, 50.2044686, 49.795693, 50.0648118, 50.1985565, 50.0034217,
      50.0250683, 50.1586977, 49.6754916;
  return raw;
}

FitOptions StrugglingOptions() {
  FitOptions options;
  options.model = Model::kSphere;
  options.loss = Loss::kCauchy;
  return options;
}

// stderr written during one fit of the struggling samples.
std::string StderrOfAFit() {
  ::testing::internal::CaptureStderr();
  const FitSummary summary = fit(StrugglingSamples(), StrugglingOptions());
  EXPECT_FALSE(summary.ok());
  return ::testing::internal::GetCapturedStderr();
}

bool HasSolverLines(const std::string& text) {
  return text.find("Linear solver failure") != std::string::npos ||
         text.find("InitGoogleLogging") != std::string::npos;
}

// One test, in order: glog's level is the process's, so the steps depend on each other.
TEST(SolverLogging, QuietOnlyWhenAskedAndOnlyWhileAsked) {
  // Unasked, the library changes nothing: Ceres' warnings reach stderr.
  const std::string unasked = StderrOfAFit();
  if (!HasSolverLines(unasked)) {
    GTEST_SKIP() << "these samples no longer make Ceres warn (the refinement changed?): "
                    "find another struggling solve, or nothing here is tested";
  }

  // A scoped guard hides them during its life, and only then.
  {
    const ScopedQuietSolverLogging quiet;
    {
      const ScopedQuietSolverLogging nested;  // another thread's fit, say
    }
    const std::string quiet_text = StderrOfAFit();
    EXPECT_FALSE(HasSolverLines(quiet_text)) << quiet_text;
  }
  EXPECT_TRUE(HasSolverLines(StderrOfAFit())) << "the level was not put back";

  // A level asked for through the environment is kept.
  ASSERT_EQ(setenv("GLOG_minloglevel", "0", 1), 0);
  EXPECT_FALSE(quiet_solver_logging());
  EXPECT_TRUE(HasSolverLines(StderrOfAFit()));
  ASSERT_EQ(unsetenv("GLOG_minloglevel"), 0);

  // An app's switch, for the rest of the process.
  EXPECT_TRUE(quiet_solver_logging());
  const std::string quiet_text = StderrOfAFit();
  EXPECT_EQ(quiet_text, "");
}

}  // namespace
}  // namespace magcal
