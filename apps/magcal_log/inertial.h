// magcal_log's accelerometer and gyroscope (protocol 3's $IMU lines, magcal/protocol.h):
// pairing each with the $MAG sample of the same seq, and the device's attitude and motion
// for the live status (tilt from level; static or moving).
#ifndef MAGCAL_APPS_MAGCAL_LOG_INERTIAL_H_
#define MAGCAL_APPS_MAGCAL_LOG_INERTIAL_H_

#include <cstdint>
#include <deque>
#include <optional>
#include <string>

#include "magcal/protocol.h"

namespace magcal::logger {

// An $IMU line is sent just before the $MAG line of its sample, with the same seq: it is
// held until the next sample, which claims it when the seq agrees.
class InertialPairing {
 public:
  // An $IMU line. One still held (no sample came between) was unclaimed.
  void on_inertial(const magcal_inertial& inertial);
  // A sample: the held $IMU when its seq is the sample's (framed), else none. Either way
  // nothing is held afterwards.
  std::optional<magcal_inertial> claim(const magcal_sample& sample);
  // $IMU lines that no sample claimed: lost $MAG lines, or out of order.
  std::int64_t unclaimed() const { return unclaimed_; }

 private:
  std::optional<magcal_inertial> held_;
  std::int64_t unclaimed_ = 0;
};

// What the accelerometer and gyroscope say about the device now.
struct Motion {
  bool known = false;  // recent samples carried accelerometer and gyroscope
  // The angle between the device's X-Y plane and the horizontal, degrees in [0, 90]:
  // that of the mean specific force over the window to the Z axis, either way up.
  double tilt_deg = 0.0;
  // Every sample in the window had |a| within kStaticAccelTolerance of standard gravity
  // and |w| below kStaticRate: the device is held still.
  bool is_static = false;
};

// Standard gravity, m/s^2, and the static test's limits: 0.05 g covers an uncalibrated
// accelerometer's scale error, 0.2 rad/s (11.5 deg/s) the MPU-9250 gyroscope's zero-rate
// offset (up to 5 deg/s) twice over. A hand turning the device for a calibration moves
// it faster.
inline constexpr double kStandardGravity = 9.80665;
inline constexpr double kStaticAccelTolerance = 0.05 * kStandardGravity;
inline constexpr double kStaticRate = 0.2;

// The Motion of the last kWindow samples.
class MotionTracker {
 public:
  static constexpr std::size_t kWindow = 25;  // 0.25 s at 100 Hz

  // Each sample logged, with its accelerometer and gyroscope or without (null).
  void add(const magcal_inertial* inertial);
  Motion motion() const;

 private:
  std::deque<magcal_inertial> window_;
  std::size_t without_ = 0;  // samples in a row without
};

// "tilt 12 deg static", "tilt 40 deg moving"; "" when not known.
std::string motion_word(const Motion& motion);

}  // namespace magcal::logger

#endif  // MAGCAL_APPS_MAGCAL_LOG_INERTIAL_H_
