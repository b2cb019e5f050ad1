// Acceptance, the end of fit(): every refusal of a fitted model, in the order a user
// needs them. A stage before it that cannot go on (invalid options, degenerate samples,
// no algebraic start, no model converged) reports its own failure; what is refused here
// is a model that was fitted.
#ifndef MAGCAL_SRC_ACCEPTANCE_H_
#define MAGCAL_SRC_ACCEPTANCE_H_

#include "magcal/fit.h"
#include "model_selection.h"

namespace magcal::internal {

// A calibration that cannot be used at all, checked as soon as it is built: invalid
// (Calibration::Validate) or with non-finite calibrated magnitudes (rms_after). Sets
// kNoConvergence and the message and returns false then.
bool check_calibration(FitSummary* summary);

// The verdict on the chosen model, its figures filled in *summary (calibration,
// coverage, and, when it is conditioned, covariance, predicted heading error and model
// error). Refused, in this order:
//   1. kIllConditioned: the data cannot pin the model down (no covariance);
//   2. kIllConditioned: a sphere or diagonal model with no larger model to measure its
//      model error against (has_reference false);
//   3. kNoConvergence: the uncertainty is not finite;
//   4. kIllConditioned: the nonlinearity guard ran (summary.stability_checked) and the
//      refits differ by more than options.stability.max_refit_ratio times what the
//      uncertainty predicts, or one did not converge (nonlinearity_guard.h);
//   5. kIllConditioned: coverage below options.min_coverage;
//   6. kHeadingErrorTooLarge: predicted heading error above options.max_heading_error_deg
//      (said to be the model's when its model error exceeds its noise part).
// 4 to 6 judge a usable fit's quality: with OnPoorQuality::kWarn they are the warnings
// of a kOk summary instead (FitSummary::warnings, also appended to the message).
// Otherwise kOk with a one-line message.
FitSummary accept(FitSummary summary, const ModelFit& chosen, bool has_reference,
                  const FitOptions& options);

}  // namespace magcal::internal

#endif  // MAGCAL_SRC_ACCEPTANCE_H_
