// The solver's messages on stderr.
//
// Ceres reports a step it could not compute ("Linear solver failure. Failed to compute a
// step: ... Cholesky factorization") through glog, whose warnings go to the process's
// stderr, prefixed once by "WARNING: Logging before InitGoogleLogging() ...". fit() turns
// every failure into a FitStatus and a message, so to a user of magcal's tools those
// lines are noise. The library never changes glog's settings itself: they belong to the
// host program, which may use glog too. A program that wants them quiet calls
// quiet_solver_logging() once, at its start, as magcal_fit and magcal_log do; a library
// that fits on behalf of a host, as the Python module does, holds a
// ScopedQuietSolverLogging during each fit instead.
#ifndef MAGCAL_SOLVER_LOGGING_H_
#define MAGCAL_SOLVER_LOGGING_H_

namespace magcal {

// Sets glog's minimum level to FATAL (a FATAL message, a crash, is still printed), so
// that Ceres' INFO, WARNING and ERROR lines are not. Does nothing, and returns false,
// when the program has initialised glog itself (google::InitGoogleLogging(): its settings
// are its own), when GLOG_minloglevel is set in the environment (someone debugging asked
// for a level), or when Ceres was built without glog (miniglog). True when it set the
// level.
bool quiet_solver_logging();

// While one exists, on any thread, glog's minimum level is FATAL, under the conditions of
// quiet_solver_logging(); when the last one goes, the level is put back as it was. The
// host's own glog messages are therefore hidden only while a fit runs.
class ScopedQuietSolverLogging {
 public:
  ScopedQuietSolverLogging();
  ~ScopedQuietSolverLogging();
  ScopedQuietSolverLogging(const ScopedQuietSolverLogging&) = delete;
  ScopedQuietSolverLogging& operator=(const ScopedQuietSolverLogging&) = delete;
};

}  // namespace magcal

#endif  // MAGCAL_SOLVER_LOGGING_H_
