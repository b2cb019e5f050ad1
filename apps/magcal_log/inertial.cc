#include "inertial.h"

#include <algorithm>
#include <cmath>

#include "text.h"

namespace magcal::logger {

void InertialPairing::on_inertial(const magcal_inertial& inertial) {
  if (held_) ++unclaimed_;
  held_ = inertial;
}

std::optional<magcal_inertial> InertialPairing::claim(const magcal_sample& sample) {
  std::optional<magcal_inertial> claimed;
  if (held_ && sample.has_seq && held_->seq == sample.seq) {
    claimed = held_;
  } else if (held_) {
    ++unclaimed_;
  }
  held_.reset();
  return claimed;
}

void MotionTracker::add(const magcal_inertial* inertial) {
  if (inertial == nullptr) {
    ++without_;
    return;
  }
  without_ = 0;
  window_.push_back(*inertial);
  if (window_.size() > kWindow) window_.pop_front();
}

Motion MotionTracker::motion() const {
  Motion motion;
  // Accelerometer and gyroscope that stopped coming (the device's 'i', a protocol 2
  // device after a restart) say nothing about now.
  if (window_.empty() || without_ >= kWindow) return motion;
  double mean[3] = {0.0, 0.0, 0.0};
  bool is_static = true;
  for (const magcal_inertial& s : window_) {
    const double a = std::hypot(s.accel[0], s.accel[1], s.accel[2]);
    const double w = std::hypot(s.gyro[0], s.gyro[1], s.gyro[2]);
    if (std::abs(a - kStandardGravity) > kStaticAccelTolerance || w > kStaticRate) {
      is_static = false;
    }
    for (int i = 0; i < 3; ++i) mean[i] += s.accel[i];
  }
  const double norm = std::hypot(mean[0], mean[1], mean[2]);
  if (!(norm > 0.0)) return motion;  // free fall: no vertical to measure from
  constexpr double kDegPerRad = 57.29577951308232;
  motion.known = true;
  motion.tilt_deg = std::acos(std::min(1.0, std::abs(mean[2]) / norm)) * kDegPerRad;
  motion.is_static = is_static;
  return motion;
}

std::string motion_word(const Motion& motion) {
  if (!motion.known) return "";
  return magcal_apps::format("tilt %.0f deg %s", motion.tilt_deg,
                             motion.is_static ? "static" : "moving");
}

}  // namespace magcal::logger
