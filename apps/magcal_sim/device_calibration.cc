#include "device_calibration.h"

#include <cstring>

namespace magcal::sim {

namespace {
constexpr std::uint32_t kSectorBytes = 32 * 1024;  // sectors 28 and 29 of an LPC1768
}  // namespace

DeviceCalibration::DeviceCalibration() : run_(std::make_unique<Calrun>()) {
  for (int slot = 0; slot < 2; ++slot) {
    sectors_[kDefaultCalstoreLayout.sector[slot]].assign(kSectorBytes, 0xFF);
  }
  flash_ = {&DeviceCalibration::erase, &DeviceCalibration::program,
            &DeviceCalibration::read, this};
  calrun_init(run_.get(), &kDefaultCalrunSettings, &flash_, &kDefaultCalstoreLayout,
              nullptr);
}

void DeviceCalibration::command(char key, std::uint32_t now_ms, std::string* out) {
  out_ = out;
  CalrunSink sink = {&DeviceCalibration::line, this};
  switch (key) {
    case 's':
      calrun_start(run_.get(), now_ms, &sink);
      break;
    case 'e':
      calrun_stop(run_.get(), now_ms, &sink);
      break;
    case 'z':
      calrun_clear(run_.get(), &sink);
      break;
    case 'g':
      calrun_get(run_.get(), &sink);
      break;
    default:
      break;
  }
  out_ = nullptr;
}

void DeviceCalibration::sample(const std::array<float, 3>& raw, std::uint32_t now_ms,
                               std::string* out) {
  out_ = out;
  calrun_add(run_.get(), raw.data());
  CalrunSink sink = {&DeviceCalibration::line, this};
  calrun_poll(run_.get(), now_ms, &sink);
  out_ = nullptr;
}

int DeviceCalibration::erase(void* context, std::uint32_t sector) {
  auto* self = static_cast<DeviceCalibration*>(context);
  auto it = self->sectors_.find(sector);
  if (it == self->sectors_.end()) return 7;  // IAP INVALID_SECTOR
  std::fill(it->second.begin(), it->second.end(), 0xFF);
  return 0;
}

int DeviceCalibration::program(void* context, std::uint32_t sector, std::uint32_t address,
                               const std::uint32_t* data, std::uint32_t bytes) {
  auto* self = static_cast<DeviceCalibration*>(context);
  auto it = self->sectors_.find(sector);
  if (it == self->sectors_.end()) return 7;  // IAP INVALID_SECTOR
  const std::uint32_t base =
      kDefaultCalstoreLayout.address[sector == kDefaultCalstoreLayout.sector[0] ? 0 : 1];
  if (address < base || address + bytes > base + kSectorBytes)
    return 3;  // DST_ADDR_ERROR
  const auto* source = reinterpret_cast<const std::uint8_t*>(data);
  for (std::uint32_t i = 0; i < bytes; ++i) {
    it->second[address - base + i] &= source[i];  // programming only clears bits
  }
  return 0;
}

const std::uint8_t* DeviceCalibration::read(void* context, std::uint32_t address) {
  auto* self = static_cast<DeviceCalibration*>(context);
  const int slot = address >= kDefaultCalstoreLayout.address[1] ? 1 : 0;
  return self->sectors_[kDefaultCalstoreLayout.sector[slot]].data() +
         (address - kDefaultCalstoreLayout.address[slot]);
}

void DeviceCalibration::line(void* context, const char* text) {
  auto* self = static_cast<DeviceCalibration*>(context);
  if (self->out_ == nullptr) return;
  *self->out_ += text;
  *self->out_ += "\r\n";
}

}  // namespace magcal::sim
