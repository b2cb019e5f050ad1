// Fuzzes fit() itself: whatever the samples and options, the result is either a
// calibration that validates and meets the acceptance limits, or a status with a reason;
// and no number the summary reports is NaN or infinite (issue 7, "no silent numerical
// failure"). Traps otherwise.
//
// Input: byte 0 picks the options (bits 0-1 model, 2-3 loss, 4 a given field strength,
// 5 the encoding); the rest are samples, as little-endian int16 triples (bit 5 clear:
// raw counts, like the AK8963's registers) or float32 triples (bit 5 set: any bit
// pattern, NaN and inf included). At most kMaxSamples are used, to keep each run short.
#include <Eigen/Core>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>

#include "magcal/fit.h"

namespace {

constexpr Eigen::Index kMaxSamples = 2048;

void check(bool condition) {
  if (!condition) __builtin_trap();
}

bool finite(double value) { return std::isfinite(value); }

void check_summary(const magcal::FitSummary& s, const magcal::FitOptions& options,
                   Eigen::Index samples) {
  check(finite(s.rms_before) && finite(s.rms_before_percent));
  check(finite(s.rms_after) && finite(s.rms_after_percent));
  check(finite(s.noise_sigma) && finite(s.loss_scale));
  check(finite(s.predicted_heading_error_deg));
  check(s.covariance.allFinite());
  check(s.calibration.offset.allFinite() && s.calibration.soft_iron.allFinite());
  check(finite(s.calibration.field_strength) && finite(s.coverage.fraction));
  check(s.offending_sample >= -1 && s.offending_sample < samples);
  for (std::int64_t index : s.outlier_indices) check(index >= 0 && index < samples);
  for (std::int64_t index : s.saturated_indices) check(index >= 0 && index < samples);
  if (!s.ok()) {
    check(!s.message.empty());
    return;
  }
  std::string why;
  check(s.calibration.Validate(&why));
  check(s.predicted_heading_error_deg <= options.max_heading_error_deg);
  check(s.coverage.fraction >= options.min_coverage);
  check(s.samples_used >= options.min_samples);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const std::uint8_t selector = data[0];
  ++data;
  --size;
  magcal::FitOptions options;
  const magcal::Model models[] = {magcal::Model::kSphere, magcal::Model::kDiagonal,
                                  magcal::Model::kSymmetric, magcal::Model::kAuto};
  const magcal::Loss losses[] = {magcal::Loss::kNone, magcal::Loss::kHuber,
                                 magcal::Loss::kCauchy, magcal::Loss::kHuber};
  options.model = models[selector & 3];
  options.loss = losses[(selector >> 2) & 3];
  if ((selector & 16) != 0) options.field_strength = 48.5;
  const bool floats = (selector & 32) != 0;

  const std::size_t stride = floats ? 12 : 6;
  const Eigen::Index n =
      std::min<Eigen::Index>(kMaxSamples, static_cast<Eigen::Index>(size / stride));
  Eigen::Matrix3Xd raw(3, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    for (int axis = 0; axis < 3; ++axis) {
      const std::uint8_t* p = data + static_cast<std::size_t>(i) * stride +
                              static_cast<std::size_t>(axis) * (stride / 3);
      if (floats) {
        float value;
        std::memcpy(&value, p, sizeof value);
        raw(axis, i) = value;
      } else {
        raw(axis, i) = static_cast<std::int16_t>(p[0] | (p[1] << 8));
      }
    }
  }
  check_summary(magcal::fit(raw, options), options, n);
  return 0;
}
