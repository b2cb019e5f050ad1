// The MPU-9250/AK8963 driver against the simulated register model.
#include "mpu9250.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "sim_mpu9250.h"

namespace magcal::firmware_test {
namespace {

Mpu9250Status BringUp(SimMpu9250& sim, Mpu9250* device) {
  return mpu9250_init(device, sim.bus(), &kDefaultMpu9250Settings);
}

// Polls until a sample is read or `limit_ms` passes.
Mpu9250Status ReadNext(SimMpu9250& sim, Mpu9250* device, Mpu9250Sample* sample,
                       int limit_ms = 50) {
  for (int i = 0; i < limit_ms; ++i) {
    const Mpu9250Status status = mpu9250_read_magnetometer(device, sim.bus(), sample);
    if (status != MPU9250_NOT_READY) return status;
    sim.advance_ms(1);
  }
  return MPU9250_NOT_READY;
}

TEST(Mpu9250Test, BringUpWritesTheExactRegisterSequence) {
  SimMpu9250 sim;
  Mpu9250 device;
  ASSERT_EQ(BringUp(sim, &device), MPU9250_OK);
  const std::vector<std::string> expected = {
      "R 68 75 -> 71",  // WHO_AM_I
      "W 68 6B 80",     // PWR_MGMT_1 = H_RESET
      "D 100",          //   reset time
      "W 68 6B 01",     // PWR_MGMT_1 = CLKSEL auto
      "W 68 6A 00",     // USER_CTRL: I2C master off
      "W 68 37 02",     // INT_PIN_CFG = BYPASS_EN
      "W 68 19 09",     // SMPLRT_DIV: 1 kHz / 10 = 100 Hz
      "W 68 1A 03",     // CONFIG: gyroscope low-pass 41 Hz
      "W 68 1B 08",     // GYRO_CONFIG: +-500 deg/s
      "W 68 1C 08",     // ACCEL_CONFIG: +-4 g
      "W 68 1D 03",     // ACCEL_CONFIG2: accelerometer low-pass 44.8 Hz
      "R 0C 00 -> 48",  // AK8963 WIA
      "W 0C 0A 00",     // CNTL1 power-down
      "D 1",
      "W 0C 0A 0F",  // CNTL1 fuse-ROM access
      "D 1",
      "R 0C 10 -> B0 B1 A5",  // ASAX..ASAZ = 176, 177, 165
      "W 0C 0A 00",           // CNTL1 power-down
      "D 1",
      "W 0C 0A 16",  // CNTL1 continuous mode 2, 16-bit
      "D 1",
      "R 0C 0A -> 16",  // CNTL1 read back
  };
  EXPECT_EQ(sim.events, expected);
  EXPECT_FALSE(sim.illegal_mode_change);
  EXPECT_EQ(sim.cntl1(), 0x16);
  EXPECT_EQ(device.who_am_i, 0x71);
  EXPECT_EQ(device.asa[0], 176);
  EXPECT_EQ(device.asa[1], 177);
  EXPECT_EQ(device.asa[2], 165);
}

TEST(Mpu9250Test, AcceptsTheMpu9255Id) {
  SimMpu9250 sim;
  sim.who_am_i = 0x73;
  Mpu9250 device;
  EXPECT_EQ(BringUp(sim, &device), MPU9250_OK);
}

TEST(Mpu9250Test, ReportsWhichStepFailed) {
  struct Case {
    const char* name;
    void (*setup)(SimMpu9250&);
    Mpu9250Status expected;
  };
  const Case cases[] = {
      {"imu missing", [](SimMpu9250& s) { s.imu_present = false; },
       MPU9250_IMU_NOT_RESPONDING},
      {"MPU-6050 id", [](SimMpu9250& s) { s.who_am_i = 0x68; }, MPU9250_IMU_WRONG_ID},
      {"no id", [](SimMpu9250& s) { s.who_am_i = 0x00; }, MPU9250_IMU_WRONG_ID},
      {"mag missing", [](SimMpu9250& s) { s.mag_present = false; },
       MPU9250_MAG_NOT_RESPONDING},
      {"wrong WIA", [](SimMpu9250& s) { s.wia = 0x00; }, MPU9250_MAG_WRONG_ID},
      {"stuck bus", [](SimMpu9250& s) { s.stuck = true; }, MPU9250_IMU_NOT_RESPONDING},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    SimMpu9250 sim;
    c.setup(sim);
    Mpu9250 device;
    EXPECT_EQ(BringUp(sim, &device), c.expected);
  }
}

TEST(Mpu9250Test, ResetTooShortIsSeenAsAMissingImu) {
  // If the chip needs longer than we wait after H_RESET, the next write is NACKed: the
  // driver reports it instead of carrying on with an unconfigured chip.
  SimMpu9250 sim;
  sim.reset_busy_ms = 150;
  Mpu9250 device;
  EXPECT_EQ(BringUp(sim, &device), MPU9250_IMU_NOT_RESPONDING);
  EXPECT_EQ(device.bus_status, I2C_NACK_ADDRESS);
}

// The datasheet's formula, in double: Hadj = H * ((ASA - 128) * 0.5 / 128 + 1).
double DatasheetAdjusted(int counts, int asa) {
  return counts * ((asa - 128) * 0.5 / 128.0 + 1.0);
}

TEST(Mpu9250Test, AdjustmentMatchesTheDatasheetForEveryAsa) {
  // Float has a 24-bit significand: one rounding of a value in [0.5, 1.5) errs by at
  // most 2^-24 relative; the three float operations stay within 4 ulp.
  constexpr double kRelativeTolerance = 4.0 * 5.96e-8;
  for (int asa = 0; asa <= 255; ++asa) {
    const double expected = DatasheetAdjusted(1, asa);
    EXPECT_NEAR(ak8963_adjustment(static_cast<std::uint8_t>(asa)), expected,
                kRelativeTolerance * expected)
        << "ASA " << asa;
  }
}

TEST(Mpu9250Test, ScalingMatchesTheDatasheetOverRandomCounts) {
  constexpr int kTrials = 2000;
  constexpr unsigned kSeed = 5;
  // |counts| <= 32760 times adjustment <= 1.5 times 0.15 is below 7400 uT; float keeps
  // 24 bits, so a handful of roundings err below 1e-6 relative.
  constexpr double kRelativeTolerance = 1e-6;
  std::mt19937 random(kSeed);
  std::uniform_int_distribution<int> count(-32760, 32760);
  std::uniform_int_distribution<int> asa(0, 255);
  for (int trial = 0; trial < kTrials; ++trial) {
    const std::int16_t counts[3] = {static_cast<std::int16_t>(count(random)),
                                    static_cast<std::int16_t>(count(random)),
                                    static_cast<std::int16_t>(count(random))};
    const int asas[3] = {asa(random), asa(random), asa(random)};
    float adjustment[3];
    for (int axis = 0; axis < 3; ++axis) {
      adjustment[axis] = ak8963_adjustment(static_cast<std::uint8_t>(asas[axis]));
    }
    float field[3];
    ak8963_scale(counts, adjustment, AK8963_UT_PER_COUNT_16BIT, field);
    for (int axis = 0; axis < 3; ++axis) {
      const double expected = DatasheetAdjusted(counts[axis], asas[axis]) * 0.15;
      EXPECT_NEAR(field[axis], expected, kRelativeTolerance * std::abs(expected) + 1e-9);
    }
  }
}

TEST(Mpu9250Test, ReadsTheFieldWithinOneCount) {
  SimMpu9250 sim;
  Mpu9250 device;
  ASSERT_EQ(BringUp(sim, &device), MPU9250_OK);
  Mpu9250Sample sample;
  ASSERT_EQ(ReadNext(sim, &device, &sample), MPU9250_OK);
  const auto counts = sim.expected_counts();
  for (int axis = 0; axis < 3; ++axis) {
    EXPECT_EQ(sample.counts[axis], counts[axis]);
    // The sensor rounds to whole counts: the error is at most half a count, one count is
    // 0.15 uT * adjustment (< 0.23 uT), plus float rounding far below that.
    const double count_uT = 0.15 * ak8963_adjustment(sim.asa[axis]);
    EXPECT_NEAR(sample.field_uT[axis], sim.field_uT[axis], 0.5 * count_uT + 1e-4);
  }
  EXPECT_EQ(sample.st2 & AK8963_ST2_BITM, AK8963_ST2_BITM);
}

TEST(Mpu9250Test, NotReadyUntilDrdyAndTheReadClearsIt) {
  SimMpu9250 sim;
  Mpu9250 device;
  ASSERT_EQ(BringUp(sim, &device), MPU9250_OK);
  Mpu9250Sample sample;
  // The first measurement ends 10 ms after the mode write; bring-up waited 1 ms since.
  EXPECT_EQ(mpu9250_read_magnetometer(&device, sim.bus(), &sample), MPU9250_NOT_READY);
  sim.advance_ms(9);
  EXPECT_EQ(mpu9250_read_magnetometer(&device, sim.bus(), &sample), MPU9250_OK);
  EXPECT_EQ(mpu9250_read_magnetometer(&device, sim.bus(), &sample), MPU9250_NOT_READY);
  EXPECT_EQ(sim.skipped_while_protected, 0);  // ST2 was read: protection released
}

TEST(Mpu9250Test, OverflowDropsTheSample) {
  SimMpu9250 sim;
  sim.field_uT = {3000.0, -1500.0, 500.0};  // |x|+|y|+|z| = 5000 >= 4912 uT
  Mpu9250 device;
  ASSERT_EQ(BringUp(sim, &device), MPU9250_OK);
  Mpu9250Sample sample;
  EXPECT_EQ(ReadNext(sim, &device, &sample), MPU9250_OVERFLOW);
  EXPECT_EQ(sample.st2 & AK8963_ST2_HOFL, AK8963_ST2_HOFL);
  sim.field_uT = {3000.0, -1500.0, 400.0};  // 4900 uT: just inside
  sim.advance_ms(10);
  EXPECT_EQ(ReadNext(sim, &device, &sample), MPU9250_OK);
}

TEST(Mpu9250Test, ReportsDataOverrun) {
  SimMpu9250 sim;
  Mpu9250 device;
  ASSERT_EQ(BringUp(sim, &device), MPU9250_OK);
  sim.advance_ms(25);  // two measurements, none read
  Mpu9250Sample sample;
  ASSERT_EQ(mpu9250_read_magnetometer(&device, sim.bus(), &sample), MPU9250_OK);
  EXPECT_EQ(sample.st1 & AK8963_ST1_DOR, AK8963_ST1_DOR);
}

TEST(Mpu9250Test, BusFailureDuringReadIsReported) {
  SimMpu9250 sim;
  Mpu9250 device;
  ASSERT_EQ(BringUp(sim, &device), MPU9250_OK);
  sim.failing_transfers = 1;
  Mpu9250Sample sample;
  EXPECT_EQ(mpu9250_read_magnetometer(&device, sim.bus(), &sample), MPU9250_BUS_FAILED);
  EXPECT_EQ(device.bus_status, I2C_TIMEOUT);
}

}  // namespace
}  // namespace magcal::firmware_test
