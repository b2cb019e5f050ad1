#include "sim_mpu9250.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace magcal::firmware_test {
namespace {

constexpr std::uint8_t kImu = 0x68;
constexpr std::uint8_t kMag = 0x0C;

std::string hex(std::uint8_t value) {
  char text[3];
  std::snprintf(text, sizeof text, "%02X", value);
  return text;
}

std::string status_suffix(I2cStatus status) {
  return status == I2C_OK ? "" : std::string(" !") + i2c_status_name(status);
}

}  // namespace

SimMpu9250::SimMpu9250()
    : bus_{&SimMpu9250::write_thunk, &SimMpu9250::write_read_thunk,
           &SimMpu9250::recover_thunk, &SimMpu9250::delay_thunk, this} {
  imu_registers_[0x6B] = 0x01;  // PWR_MGMT_1 reset value
}

void SimMpu9250::advance_ms(std::uint64_t ms) {
  for (std::uint64_t i = 0; i < ms; ++i) {
    ++now_ms_;
    if (continuous2() && now_ms_ >= next_measurement_ms_) {
      next_measurement_ms_ += 10;
      if (!mag_frozen) measure();
    }
  }
}

std::array<std::int16_t, 3> SimMpu9250::expected_counts() const {
  const bool bits16 = (cntl1_ & 0x10) != 0;
  const double uT_per_count = bits16 ? 0.15 : 0.6;
  const double limit = bits16 ? 32760.0 : 8190.0;
  std::array<std::int16_t, 3> counts{};
  for (int axis = 0; axis < 3; ++axis) {
    const double adjustment = (asa[axis] - 128.0) / 256.0 + 1.0;
    const double raw = std::round(field_uT[axis] / (uT_per_count * adjustment));
    counts[axis] = static_cast<std::int16_t>(std::clamp(raw, -limit, limit));
  }
  return counts;
}

namespace {

std::array<std::int16_t, 3> inertial_counts(const std::array<double, 3>& value,
                                            double lsb_per_unit) {
  std::array<std::int16_t, 3> counts{};
  for (int axis = 0; axis < 3; ++axis) {
    counts[axis] = static_cast<std::int16_t>(
        std::clamp(std::round(value[axis] * lsb_per_unit), -32767.0, 32767.0));
  }
  return counts;
}

}  // namespace

std::array<std::int16_t, 3> SimMpu9250::expected_accel_counts() const {
  const int fs = (imu_registers_[0x1C] >> 3) & 0x03;
  return inertial_counts(accel_mps2, (16384 >> fs) / 9.80665);
}

std::array<std::int16_t, 3> SimMpu9250::expected_gyro_counts() const {
  const int fs = (imu_registers_[0x1B] >> 3) & 0x03;
  return inertial_counts(gyro_radps, 131.0 / (1 << fs) * 180.0 / 3.14159265358979323846);
}

void SimMpu9250::measure() {
  ++measurements;
  if (protected_) {
    ++skipped_while_protected;
    return;
  }
  const auto counts = expected_counts();
  for (int axis = 0; axis < 3; ++axis) {
    const auto value = static_cast<std::uint16_t>(counts[axis]);
    data_[2 * axis] = static_cast<std::uint8_t>(value & 0xFF);
    data_[2 * axis + 1] = static_cast<std::uint8_t>(value >> 8);
  }
  const double sum =
      std::abs(field_uT[0]) + std::abs(field_uT[1]) + std::abs(field_uT[2]);
  st2_ = static_cast<std::uint8_t>((cntl1_ & 0x10) | (sum >= 4912.0 ? 0x08 : 0x00));
  if (st1_ & 0x01) st1_ |= 0x02;  // previous sample never read: data overrun
  st1_ |= 0x01;
}

bool SimMpu9250::imu_answers() const { return imu_present && now_ms_ >= imu_ready_ms_; }

bool SimMpu9250::mag_answers() const {
  return mag_present && (imu_registers_[0x37] & 0x02) != 0 &&
         (imu_registers_[0x6A] & 0x20) == 0;
}

I2cStatus SimMpu9250::check_transfer(std::uint8_t address) {
  if (stuck) return I2C_TIMEOUT;
  if (failing_transfers > 0) {
    --failing_transfers;
    return I2C_TIMEOUT;
  }
  if (address == kImu && imu_answers()) return I2C_OK;
  if (address == kMag && mag_answers()) return I2C_OK;
  return I2C_NACK_ADDRESS;
}

void SimMpu9250::write_register(std::uint8_t address, std::uint8_t reg,
                                std::uint8_t value) {
  if (address == kImu) {
    if (reg == 0x6B && (value & 0x80)) {
      imu_registers_.fill(0);
      imu_registers_[0x6B] = 0x01;
      imu_ready_ms_ = now_ms_ + reset_busy_ms;
      return;
    }
    if (reg < imu_registers_.size()) imu_registers_[reg] = value;
    return;
  }
  if (reg != 0x0A) return;  // only CNTL1 is modelled among the AK8963's writables
  const std::uint8_t old_mode = cntl1_ & 0x0F;
  const std::uint8_t new_mode = value & 0x0F;
  if (new_mode != 0) {
    if (old_mode != 0 || now_ms_ < power_down_since_ms_ + 1) illegal_mode_change = true;
  } else if (old_mode != 0) {
    power_down_since_ms_ = now_ms_;
  }
  cntl1_ = value;
  st1_ = 0;
  protected_ = false;
  if (continuous2()) next_measurement_ms_ = now_ms_ + 10;
}

std::uint8_t SimMpu9250::read_register(std::uint8_t address, std::uint8_t reg) {
  if (address == kImu) {
    if (reg == 0x75) return who_am_i;
    if (reg >= 0x3B && reg <= 0x48) {
      // Accelerometer X, Y, Z, the temperature (0 here), gyroscope X, Y, Z.
      if (reg >= 0x41 && reg <= 0x42) return 0x00;
      const bool accel = reg < 0x41;
      const int axis = (reg - (accel ? 0x3B : 0x43)) / 2;
      const auto counts = accel ? expected_accel_counts() : expected_gyro_counts();
      const auto value = static_cast<std::uint16_t>(counts[axis]);
      return static_cast<std::uint8_t>(
          (reg - (accel ? 0x3B : 0x43)) % 2 == 0 ? value >> 8 : value & 0xFF);
    }
    return reg < imu_registers_.size() ? imu_registers_[reg] : 0;
  }
  switch (reg) {
    case 0x00:
      return wia;
    case 0x02:
      return st1_;
    case 0x03:
    case 0x04:
    case 0x05:
    case 0x06:
    case 0x07:
    case 0x08:
      st1_ &= static_cast<std::uint8_t>(~0x03);
      protected_ = true;
      return data_[reg - 0x03];
    case 0x09:
      st1_ &= static_cast<std::uint8_t>(~0x03);
      protected_ = false;
      return st2_;
    case 0x0A:
      return cntl1_;
    case 0x10:
    case 0x11:
    case 0x12:
      return (cntl1_ & 0x0F) == 0x0F ? asa[reg - 0x10] : 0x00;
    default:
      return 0;
  }
}

I2cStatus SimMpu9250::write_thunk(void* context, std::uint8_t address,
                                  const std::uint8_t* data, std::size_t length) {
  auto* sim = static_cast<SimMpu9250*>(context);
  const I2cStatus status = sim->check_transfer(address);
  std::string event = "W " + hex(address);
  for (std::size_t i = 0; i < length; ++i) event += " " + hex(data[i]);
  sim->events.push_back(event + status_suffix(status));
  if (status != I2C_OK || length == 0) return status;
  for (std::size_t i = 1; i < length; ++i) {
    sim->write_register(address, static_cast<std::uint8_t>(data[0] + i - 1), data[i]);
  }
  return I2C_OK;
}

I2cStatus SimMpu9250::write_read_thunk(void* context, std::uint8_t address,
                                       const std::uint8_t* tx, std::size_t tx_length,
                                       std::uint8_t* rx, std::size_t rx_length) {
  auto* sim = static_cast<SimMpu9250*>(context);
  I2cStatus status = sim->check_transfer(address);
  if (status == I2C_OK && address == kImu && tx_length == 1 && tx[0] == 0x3B &&
      sim->failing_inertial_reads > 0) {
    --sim->failing_inertial_reads;
    status = I2C_TIMEOUT;
  }
  std::string event = "R " + hex(address);
  for (std::size_t i = 0; i < tx_length; ++i) event += " " + hex(tx[i]);
  if (status != I2C_OK || tx_length != 1) {
    sim->events.push_back(event + status_suffix(status));
    return status == I2C_OK ? I2C_BUS_ERROR : status;
  }
  event += " ->";
  for (std::size_t i = 0; i < rx_length; ++i) {
    rx[i] = sim->read_register(address, static_cast<std::uint8_t>(tx[0] + i));
    event += " " + hex(rx[i]);
  }
  sim->events.push_back(event);
  return I2C_OK;
}

I2cStatus SimMpu9250::recover_thunk(void* context) {
  auto* sim = static_cast<SimMpu9250*>(context);
  ++sim->recover_calls;
  sim->stuck = false;
  sim->events.push_back("X");
  return I2C_OK;
}

void SimMpu9250::delay_thunk(void* context, std::uint32_t ms) {
  auto* sim = static_cast<SimMpu9250*>(context);
  sim->events.push_back("D " + std::to_string(ms));
  sim->advance_ms(ms);
}

}  // namespace magcal::firmware_test
