// FitOptions and its parts: the names of the enumerations, their parsing, Validate().
#include <cmath>
#include <string>
#include <utility>

#include "algebraic_fit.h"
#include "magcal/fit.h"
#include "parse_name.h"

namespace magcal {

const char* to_string(Model model) {
  switch (model) {
    case Model::kSphere:
      return "sphere";
    case Model::kDiagonal:
      return "diagonal";
    case Model::kSymmetric:
      return "symmetric";
    case Model::kAuto:
      return "auto";
  }
  return "unknown";
}

const char* to_string(Loss loss) {
  switch (loss) {
    case Loss::kNone:
      return "none";
    case Loss::kHuber:
      return "huber";
    case Loss::kCauchy:
      return "cauchy";
  }
  return "unknown";
}

const char* to_string(FitStatus status) {
  switch (status) {
    case FitStatus::kOk:
      return "ok";
    case FitStatus::kInvalidOptions:
      return "invalid options";
    case FitStatus::kTooFewSamples:
      return "too few samples";
    case FitStatus::kDegenerate:
      return "degenerate data";
    case FitStatus::kNotEllipsoid:
      return "not an ellipsoid";
    case FitStatus::kNoConvergence:
      return "no convergence";
    case FitStatus::kIllConditioned:
      return "ill-conditioned";
    case FitStatus::kHeadingErrorTooLarge:
      return "heading error too large";
  }
  return "unknown";
}

bool parse_model(const std::string& text, Model* model) {
  return internal::parse_name(
      text, {Model::kSphere, Model::kDiagonal, Model::kSymmetric, Model::kAuto}, model);
}

bool parse_loss(const std::string& text, Loss* loss) {
  return internal::parse_name(text, {Loss::kNone, Loss::kHuber, Loss::kCauchy}, loss);
}

const char* to_string(Weighting weighting) {
  switch (weighting) {
    case Weighting::kDirectionBalanced:
      return "balanced";
    case Weighting::kTime:
      return "time";
  }
  return "unknown";
}

bool parse_weighting(const std::string& text, Weighting* weighting) {
  return internal::parse_name(text, {Weighting::kDirectionBalanced, Weighting::kTime},
                              weighting);
}

const char* to_string(AttitudesOfUse attitudes) {
  switch (attitudes) {
    case AttitudesOfUse::kAuto:
      return "auto";
    case AttitudesOfUse::kLevel:
      return "level";
    case AttitudesOfUse::kAny:
      return "any";
  }
  return "unknown";
}

bool parse_attitudes(const std::string& text, AttitudesOfUse* attitudes) {
  return internal::parse_name(
      text, {AttitudesOfUse::kAuto, AttitudesOfUse::kLevel, AttitudesOfUse::kAny},
      attitudes);
}

const char* to_string(FitSummary::HeadingEnvelope envelope) {
  switch (envelope) {
    case FitSummary::HeadingEnvelope::kVertical:
      return "every heading at the tilts visited";
    case FitSummary::HeadingEnvelope::kSweepAxis:
      return "the sweep about its axis";
    case FitSummary::HeadingEnvelope::kSphere:
      return "every attitude";
  }
  return "unknown";
}

const char* to_string(FitSummary::InclinationSource source) {
  switch (source) {
    case FitSummary::InclinationSource::kGiven:
      return "given";
    case FitSummary::InclinationSource::kAccelerometer:
      return "accelerometer";
    case FitSummary::InclinationSource::kSweep:
      return "sweep";
    case FitSummary::InclinationSource::kAssumed:
      return "assumed";
  }
  return "unknown";
}

bool RobustOptions::Validate(std::string* error) const {
  auto fail = [error](std::string why) {
    if (error != nullptr) *error = std::move(why);
    return false;
  };
  const std::pair<const char*, double> positive[] = {
      {"outlier_sigmas", outlier_sigmas},
      {"outlier_excess", outlier_excess},
      {"loss_scale_sigmas", loss_scale_sigmas},
      {"rescale_tolerance", rescale_tolerance},
      {"clip_sigmas", clip_sigmas},
      {"start_trim_sigmas", start_trim_sigmas}};
  for (const auto& [name, value] : positive) {
    if (!(value > 0.0) || !std::isfinite(value)) {
      return fail(std::string(name) + " must be a positive finite number");
    }
  }
  if (!(outlier_tail_probability > 0.0 && outlier_tail_probability < 1.0)) {
    return fail("outlier_tail_probability must be a probability in (0, 1)");
  }
  if (!(max_median_relative_residual > 0.0 && max_median_relative_residual < 1.0)) {
    return fail("max_median_relative_residual must be a fraction in (0, 1)");
  }
  if (min_clipped_samples < 1) return fail("min_clipped_samples must be at least 1");
  if (start_trim_rounds < 0) return fail("start_trim_rounds must be at least 0");
  return true;
}

bool BalanceOptions::Validate(std::string* error) const {
  auto fail = [error](const char* why) {
    if (error != nullptr) *error = why;
    return false;
  };
  if (!(cells >= 1 && cells <= 1000000))
    return fail("cells must be between 1 and 1000000");
  if (!(cap >= 1.0) || !std::isfinite(cap))
    return fail("cap must be a finite number >= 1");
  if (!(min_median_count >= 1.0) || !std::isfinite(min_median_count)) {
    return fail("min_median_count must be a finite number >= 1");
  }
  return true;
}

bool UncertaintyOptions::Validate(std::string* error) const {
  auto fail = [error](const char* why) {
    if (error != nullptr) *error = why;
    return false;
  };
  if (time_blocks < 2) return fail("time_blocks must be at least 2");
  if (repeat_cells < 1) return fail("repeat_cells must be at least 1");
  if (min_revisited_cells < 2) return fail("min_revisited_cells must be at least 2");
  if (!(significance > 0.0) || !std::isfinite(significance)) {
    return fail("significance must be a positive finite number");
  }
  return true;
}

bool StabilityOptions::Validate(std::string* error) const {
  auto fail = [error](const char* why) {
    if (error != nullptr) *error = why;
    return false;
  };
  if (!(max_refit_ratio >= 0.0) || !std::isfinite(max_refit_ratio)) {
    return fail("max_refit_ratio must be a finite number >= 0");
  }
  if (!(check_below_reciprocal_condition >= 0.0 &&
        check_below_reciprocal_condition <= 1.0)) {
    return fail("check_below_reciprocal_condition must be between 0 and 1");
  }
  if (max_refit_samples < 10) return fail("max_refit_samples must be at least 10");
  return true;
}

bool AccelerometerOptions::Validate(std::string* error) const {
  auto fail = [error](const char* why) {
    if (error != nullptr) *error = why;
    return false;
  };
  if (!(static_tolerance > 0.0 && static_tolerance < 1.0)) {
    return fail("static_tolerance must be a fraction in (0, 1)");
  }
  if (!(static_rate_radps > 0.0) || !std::isfinite(static_rate_radps)) {
    return fail("static_rate_radps must be a positive finite number");
  }
  return true;
}

bool GyroscopeOptions::Validate(std::string* error) const {
  auto fail = [error](const char* why) {
    if (error != nullptr) *error = why;
    return false;
  };
  if (!(pair_seconds > 0.0) || !std::isfinite(pair_seconds)) {
    return fail("pair_seconds must be a positive finite number");
  }
  if (!(max_delay_s > 0.0) || !std::isfinite(max_delay_s)) {
    return fail("max_delay_s must be a positive finite number");
  }
  if (!(max_shift_ratio > 0.0)) return fail("max_shift_ratio must be positive");
  return true;
}

bool FitOptions::Validate(std::string* error) const {
  auto fail = [error](std::string why) {
    if (error != nullptr) *error = std::move(why);
    return false;
  };
  switch (model) {
    case Model::kSphere:
    case Model::kDiagonal:
    case Model::kSymmetric:
    case Model::kAuto:
      break;
    default:
      return fail("model: unknown value");
  }
  switch (loss) {
    case Loss::kNone:
    case Loss::kHuber:
    case Loss::kCauchy:
      break;
    default:
      return fail("loss: unknown value");
  }
  if (!std::isfinite(loss_scale)) return fail("loss_scale must be finite");
  if (field_strength.has_value() &&
      !(*field_strength >= internal::kMinTypicalMagnitude &&
        *field_strength <= internal::kMaxTypicalMagnitude)) {
    return fail("field_strength must be a positive number between 1e-20 and 1e20");
  }
  if (!(max_heading_error_deg > 0.0) || !std::isfinite(max_heading_error_deg)) {
    return fail("max_heading_error_deg must be a positive finite number of degrees");
  }
  if (min_samples < 10) {
    return fail("min_samples must be at least 10 (9 parameters + 1)");
  }
  if (!(min_coverage >= 0.0 && min_coverage <= 1.0)) {
    return fail("min_coverage must be a fraction in [0, 1]");
  }
  if (max_iterations < 1) return fail("max_iterations must be at least 1");
  if (num_threads < 1) return fail("num_threads must be at least 1");
  switch (on_poor_quality) {
    case OnPoorQuality::kRefuse:
    case OnPoorQuality::kWarn:
      break;
    default:
      return fail("on_poor_quality: unknown value");
  }
  std::string why;
  if (!coverage.Validate(&why)) return fail("coverage: " + why);
  if (!robust.Validate(&why)) return fail("robust." + why);
  switch (weighting) {
    case Weighting::kDirectionBalanced:
    case Weighting::kTime:
      break;
    default:
      return fail("weighting: unknown value");
  }
  switch (attitudes) {
    case AttitudesOfUse::kAuto:
    case AttitudesOfUse::kLevel:
    case AttitudesOfUse::kAny:
      break;
    default:
      return fail("attitudes: unknown value");
  }
  if (!balance.Validate(&why)) return fail("balance." + why);
  if (!uncertainty.Validate(&why)) return fail("uncertainty." + why);
  if (!stability.Validate(&why)) return fail("stability." + why);
  if (!accelerometer.Validate(&why)) return fail("accelerometer." + why);
  if (!gyroscope.Validate(&why)) return fail("gyroscope." + why);
  if (inclination_deg.has_value() &&
      !(*inclination_deg >= -90.0 && *inclination_deg <= 90.0)) {
    return fail("inclination_deg must be between -90 and 90 degrees");
  }
  if (!(min_reciprocal_condition > 0.0) || !(min_reciprocal_condition < 1.0)) {
    return fail("min_reciprocal_condition must be in (0, 1)");
  }
  return true;
}

}  // namespace magcal
