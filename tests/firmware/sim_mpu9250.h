// A simulated I2C bus carrying an MPU-9250 and its AK8963, for host tests of the
// firmware.
//
// Register model (InvenSense register map, AKM AK8963 datasheet):
//   MPU-9250 at 0x68: WHO_AM_I (0x75) reads who_am_i; PWR_MGMT_1 = 0x80 resets every
//     register and the chip NACKs for reset_busy_ms; the AK8963 is reachable at 0x0C only
//     while INT_PIN_CFG.BYPASS_EN is set and USER_CTRL.I2C_MST_EN is clear.
//     ACCEL_XOUT_H..GYRO_ZOUT_L (0x3B..0x48) read accel_mps2 and gyro_radps (its own
//     frame) as big-endian counts at the full scale that ACCEL_CONFIG (0x1C) and
//     GYRO_CONFIG (0x1B) select: 16384 >> FS_SEL LSB per g, 131 / 2^FS_SEL LSB per
//     deg/s, rounded, clamped to +-32767.
//   AK8963 at 0x0C: WIA reads wia; ASAX..ASAZ read asa only in fuse-ROM mode (else 0);
//     CNTL1 mode changes must pass through power-down and wait there (>= 1 sim ms; the
//     datasheet asks 100 us), otherwise illegal_mode_change is set. In continuous mode 2
//     a measurement completes every 10 ms: counts = round(field / (0.15 uT *
//     adjustment)), clamped to +-32760 (16 bit) or +-8190 (14 bit, 0.6 uT), ST1.DRDY set
//     (DOR too if DRDY was still set), ST2.HOFL set when |x|+|y|+|z| >= 4912 uT, ST2.BITM
//     mirrors CNTL1.BIT. Reading HXL..HZH or ST2 clears DRDY and DOR; reading a data
//     register starts data protection (measurements are skipped) until ST2 is read.
// Faults: imu_present / mag_present false -> NACK; stuck -> every transfer times out
// until recover(); failing_transfers > 0 -> that many transfers time out;
// failing_inertial_reads > 0 -> that many reads of the accelerometer and gyroscope time
// out. Time is
// simulated: delay_ms and advance_ms() move it; transfers take none.
#ifndef MAGCAL_TESTS_FIRMWARE_SIM_MPU9250_H_
#define MAGCAL_TESTS_FIRMWARE_SIM_MPU9250_H_

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "i2c_bus.h"

namespace magcal::firmware_test {

class SimMpu9250 {
 public:
  SimMpu9250();
  SimMpu9250(const SimMpu9250&) = delete;
  SimMpu9250& operator=(const SimMpu9250&) = delete;

  const I2cBus* bus() const { return &bus_; }
  std::uint64_t now_ms() const { return now_ms_; }
  void advance_ms(std::uint64_t ms);

  // Configuration; change any time.
  bool imu_present = true;
  bool mag_present = true;
  std::uint8_t who_am_i = 0x71;
  std::uint8_t wia = 0x48;
  std::array<std::uint8_t, 3> asa = {176, 177, 165};     // typical fuse-ROM values
  std::array<double, 3> field_uT = {22.5, -8.25, 41.0};  // true field, AK8963 frame
  // True specific force (m/s^2) and rate (rad/s), the accelerometer's frame.
  std::array<double, 3> accel_mps2 = {0.35, -0.2, 9.78};
  std::array<double, 3> gyro_radps = {0.012, -0.034, 0.5};
  std::uint32_t reset_busy_ms = 50;  // NACK time after H_RESET
  bool mag_frozen = false;           // no more measurements
  bool stuck = false;                // every transfer times out until recover()
  int failing_transfers = 0;         // this many next transfers time out
  int failing_inertial_reads = 0;    // this many next reads of 0x3B.. at 0x68 time out

  // Observation.
  // One line per bus event: "W 68 6B 80" (write), "R 0C 03 -> 01 02" (read),
  // "D 100" (delay ms), "X" (recover); a failed transfer ends in " !<status>".
  std::vector<std::string> events;
  bool illegal_mode_change = false;
  int recover_calls = 0;
  int measurements = 0;
  int skipped_while_protected = 0;
  std::uint8_t cntl1() const { return cntl1_; }

  // The counts the AK8963 would report for `field_uT` with the current ASA and mode.
  std::array<std::int16_t, 3> expected_counts() const;
  // The accelerometer's and the gyroscope's counts for accel_mps2 and gyro_radps at the
  // full scales configured now (g = 9.80665).
  std::array<std::int16_t, 3> expected_accel_counts() const;
  std::array<std::int16_t, 3> expected_gyro_counts() const;

 private:
  static I2cStatus write_thunk(void* context, std::uint8_t address,
                               const std::uint8_t* data, std::size_t length);
  static I2cStatus write_read_thunk(void* context, std::uint8_t address,
                                    const std::uint8_t* tx, std::size_t tx_length,
                                    std::uint8_t* rx, std::size_t rx_length);
  static I2cStatus recover_thunk(void* context);
  static void delay_thunk(void* context, std::uint32_t ms);

  I2cStatus check_transfer(std::uint8_t address);
  bool imu_answers() const;
  bool mag_answers() const;
  void write_register(std::uint8_t address, std::uint8_t reg, std::uint8_t value);
  std::uint8_t read_register(std::uint8_t address, std::uint8_t reg);
  void measure();
  bool continuous2() const { return (cntl1_ & 0x0F) == 0x06; }

  I2cBus bus_;
  std::uint64_t now_ms_ = 0;
  // MPU-9250
  std::array<std::uint8_t, 128> imu_registers_{};
  std::uint64_t imu_ready_ms_ = 0;
  // AK8963
  std::uint8_t cntl1_ = 0;
  std::uint8_t st1_ = 0;
  std::uint8_t st2_ = 0;
  std::array<std::uint8_t, 6> data_{};
  bool protected_ = false;
  std::uint64_t next_measurement_ms_ = 0;
  std::uint64_t power_down_since_ms_ = 0;
};

}  // namespace magcal::firmware_test

#endif  // MAGCAL_TESTS_FIRMWARE_SIM_MPU9250_H_
