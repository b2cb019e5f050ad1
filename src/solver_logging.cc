#include "magcal/solver_logging.h"

#include <cstdlib>
#include <mutex>

#if MAGCAL_HAVE_GLOG
#include <glog/logging.h>
#endif

namespace magcal {
namespace {

// glog's level may be set here: the program has not initialised glog (its settings are
// then its own) and nobody asked for a level through the environment (glog read
// GLOG_minloglevel into FLAGS_minloglevel when it started: keep that).
bool may_set_level() {
#if MAGCAL_HAVE_GLOG
  return !google::IsGoogleLoggingInitialized() &&
         std::getenv("GLOG_minloglevel") == nullptr;
#else
  return false;
#endif
}

// The ScopedQuietSolverLogging alive, and the level there was before the first.
std::mutex g_scoped_mutex;
int g_scoped_count = 0;
bool g_scoped_set = false;
int g_scoped_saved_level = 0;

}  // namespace

bool quiet_solver_logging() {
  if (!may_set_level()) return false;
#if MAGCAL_HAVE_GLOG
  FLAGS_minloglevel = google::GLOG_FATAL;
#endif
  return true;
}

ScopedQuietSolverLogging::ScopedQuietSolverLogging() {
  std::lock_guard<std::mutex> lock(g_scoped_mutex);
  if (g_scoped_count++ > 0) return;
#if MAGCAL_HAVE_GLOG
  g_scoped_set = may_set_level();
  if (g_scoped_set) {
    g_scoped_saved_level = FLAGS_minloglevel;
    FLAGS_minloglevel = google::GLOG_FATAL;
  }
#endif
}

ScopedQuietSolverLogging::~ScopedQuietSolverLogging() {
  std::lock_guard<std::mutex> lock(g_scoped_mutex);
  if (--g_scoped_count > 0 || !g_scoped_set) return;
#if MAGCAL_HAVE_GLOG
  FLAGS_minloglevel = g_scoped_saved_level;
#endif
  g_scoped_set = false;
}

}  // namespace magcal
