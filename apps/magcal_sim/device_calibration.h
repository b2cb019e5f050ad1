// The on-device calibration of magcal_sim's simulated device: the firmware's own run
// (firmware/app/calrun.h, built for the host) with its flash in memory, so that the
// simulated device answers the commands of protocol 2 (s start a run, e end it and fit,
// z clear, g get; docs/protocol.md) with the lines the firmware sends. The calibration
// is kept for as long as the simulator runs.
#ifndef MAGCAL_APPS_MAGCAL_SIM_DEVICE_CALIBRATION_H_
#define MAGCAL_APPS_MAGCAL_SIM_DEVICE_CALIBRATION_H_

#include <array>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "calrun.h"

namespace magcal::sim {

class DeviceCalibration {
 public:
  DeviceCalibration();
  DeviceCalibration(const DeviceCalibration&) = delete;
  DeviceCalibration& operator=(const DeviceCalibration&) = delete;

  // A byte the reader sent; the lines the device answers with ("...\r\n") appended to
  // *out. Bytes other than s, e, z and g are ignored (the simulated device streams raw
  // samples only, so c, f, r and ? have nothing to act on).
  void command(char key, std::uint32_t now_ms, std::string* out);
  // A raw sample as sent (device units): fitted during a run; a progress line when due.
  void sample(const std::array<float, 3>& raw, std::uint32_t now_ms, std::string* out);

 private:
  static int erase(void* context, std::uint32_t sector);
  static int program(void* context, std::uint32_t sector, std::uint32_t address,
                     const std::uint32_t* data, std::uint32_t bytes);
  static const std::uint8_t* read(void* context, std::uint32_t address);
  static void line(void* context, const char* text);

  // The two sectors of kDefaultCalstoreLayout, erased (0xFF) at start.
  std::map<std::uint32_t, std::vector<std::uint8_t>> sectors_;
  CalstoreFlash flash_{};
  std::unique_ptr<Calrun> run_;  // about 12 KB
  std::string* out_ = nullptr;   // where the current call's lines go
};

}  // namespace magcal::sim

#endif  // MAGCAL_APPS_MAGCAL_SIM_DEVICE_CALIBRATION_H_
