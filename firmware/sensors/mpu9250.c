#include "mpu9250.h"

const Mpu9250Settings kDefaultMpu9250Settings = {
    MPU9250_ADDRESS_AD0_LOW, /* imu_address */
    100,                     /* reset_delay_ms */
    1,                       /* mode_delay_ms */
};

float ak8963_adjustment(uint8_t asa) { return ((float)asa - 128.0f) / 256.0f + 1.0f; }

void ak8963_scale(const int16_t counts[3], const float adjustment[3], float uT_per_count,
                  float field_uT[3]) {
  for (int axis = 0; axis < 3; ++axis) {
    field_uT[axis] = (float)counts[axis] * adjustment[axis] * uT_per_count;
  }
}

/* Writes one AK8963 CNTL1 mode, then waits the mode-change time. */
static I2cStatus ak8963_set_mode(const I2cBus* bus, const Mpu9250Settings* settings,
                                 uint8_t mode) {
  const I2cStatus status =
      i2c_bus_write_register(bus, AK8963_ADDRESS, AK8963_REG_CNTL1, mode);
  if (status == I2C_OK) bus->delay_ms(bus->context, settings->mode_delay_ms);
  return status;
}

Mpu9250Status mpu9250_init(Mpu9250* device, const I2cBus* bus,
                           const Mpu9250Settings* settings) {
  const uint8_t imu = settings->imu_address;
  I2cStatus status;
  device->imu_address = imu;
  device->who_am_i = 0;
  device->wia = 0;
  device->cntl1 = 0;
  device->bus_status = I2C_OK;

#define MPU9250_TRY(call, failure) \
  do {                             \
    status = (call);               \
    if (status != I2C_OK) {        \
      device->bus_status = status; \
      return (failure);            \
    }                              \
  } while (0)

  MPU9250_TRY(
      i2c_bus_read_registers(bus, imu, MPU9250_REG_WHO_AM_I, &device->who_am_i, 1),
      MPU9250_IMU_NOT_RESPONDING);
  if (device->who_am_i != MPU9250_WHO_AM_I_MPU9250 &&
      device->who_am_i != MPU9250_WHO_AM_I_MPU9255) {
    return MPU9250_IMU_WRONG_ID;
  }
  MPU9250_TRY(i2c_bus_write_register(bus, imu, MPU9250_REG_PWR_MGMT_1,
                                     MPU9250_PWR_MGMT_1_H_RESET),
              MPU9250_IMU_NOT_RESPONDING);
  bus->delay_ms(bus->context, settings->reset_delay_ms);
  MPU9250_TRY(i2c_bus_write_register(bus, imu, MPU9250_REG_PWR_MGMT_1,
                                     MPU9250_PWR_MGMT_1_CLKSEL_AUTO),
              MPU9250_IMU_NOT_RESPONDING);
  MPU9250_TRY(i2c_bus_write_register(bus, imu, MPU9250_REG_USER_CTRL, 0x00),
              MPU9250_IMU_NOT_RESPONDING);
  MPU9250_TRY(i2c_bus_write_register(bus, imu, MPU9250_REG_INT_PIN_CFG,
                                     MPU9250_INT_PIN_CFG_BYPASS_EN),
              MPU9250_IMU_NOT_RESPONDING);
  {
    /* The accelerometer and gyroscope: 100 Hz, low-pass filtered, +-4 g, +-500 deg/s. */
    static const uint8_t kInertialSetup[][2] = {
        {MPU9250_REG_SMPLRT_DIV, MPU9250_SMPLRT_DIV_100HZ},
        {MPU9250_REG_CONFIG, MPU9250_CONFIG_DLPF_41HZ},
        {MPU9250_REG_GYRO_CONFIG, MPU9250_GYRO_CONFIG_500DPS},
        {MPU9250_REG_ACCEL_CONFIG, MPU9250_ACCEL_CONFIG_4G},
        {MPU9250_REG_ACCEL_CONFIG2, MPU9250_ACCEL_CONFIG2_DLPF_45HZ}};
    for (unsigned i = 0; i < sizeof kInertialSetup / sizeof kInertialSetup[0]; ++i) {
      MPU9250_TRY(
          i2c_bus_write_register(bus, imu, kInertialSetup[i][0], kInertialSetup[i][1]),
          MPU9250_IMU_NOT_RESPONDING);
    }
  }

  MPU9250_TRY(
      i2c_bus_read_registers(bus, AK8963_ADDRESS, AK8963_REG_WIA, &device->wia, 1),
      MPU9250_MAG_NOT_RESPONDING);
  if (device->wia != AK8963_WIA_VALUE) return MPU9250_MAG_WRONG_ID;

  MPU9250_TRY(ak8963_set_mode(bus, settings, AK8963_CNTL1_POWER_DOWN),
              MPU9250_MAG_NOT_RESPONDING);
  MPU9250_TRY(ak8963_set_mode(bus, settings, AK8963_CNTL1_FUSE_ROM),
              MPU9250_MAG_NOT_RESPONDING);
  MPU9250_TRY(
      i2c_bus_read_registers(bus, AK8963_ADDRESS, AK8963_REG_ASAX, device->asa, 3),
      MPU9250_MAG_NOT_RESPONDING);
  for (int axis = 0; axis < 3; ++axis) {
    device->adjustment[axis] = ak8963_adjustment(device->asa[axis]);
  }
  MPU9250_TRY(ak8963_set_mode(bus, settings, AK8963_CNTL1_POWER_DOWN),
              MPU9250_MAG_NOT_RESPONDING);
  MPU9250_TRY(ak8963_set_mode(bus, settings, AK8963_CNTL1_CONTINUOUS2_16BIT),
              MPU9250_MAG_NOT_RESPONDING);
  MPU9250_TRY(
      i2c_bus_read_registers(bus, AK8963_ADDRESS, AK8963_REG_CNTL1, &device->cntl1, 1),
      MPU9250_MAG_NOT_RESPONDING);
#undef MPU9250_TRY
  if (device->cntl1 != AK8963_CNTL1_CONTINUOUS2_16BIT) return MPU9250_MAG_MODE_FAILED;
  return MPU9250_OK;
}

Mpu9250Status mpu9250_read_magnetometer(Mpu9250* device, const I2cBus* bus,
                                        Mpu9250Sample* sample) {
  I2cStatus status =
      i2c_bus_read_registers(bus, AK8963_ADDRESS, AK8963_REG_ST1, &sample->st1, 1);
  if (status != I2C_OK) {
    device->bus_status = status;
    return MPU9250_BUS_FAILED;
  }
  if ((sample->st1 & AK8963_ST1_DRDY) == 0) return MPU9250_NOT_READY;

  /* HXL..HZH and ST2 in one burst: the ST2 read tells the AK8963 the read is over. */
  uint8_t bytes[7];
  status =
      i2c_bus_read_registers(bus, AK8963_ADDRESS, AK8963_REG_HXL, bytes, sizeof bytes);
  if (status != I2C_OK) {
    device->bus_status = status;
    return MPU9250_BUS_FAILED;
  }
  for (int axis = 0; axis < 3; ++axis) {
    sample->counts[axis] = (int16_t)(uint16_t)((uint16_t)bytes[2 * axis] |
                                               ((uint16_t)bytes[2 * axis + 1] << 8));
  }
  sample->st2 = bytes[6];
  if (sample->st2 & AK8963_ST2_HOFL) return MPU9250_OVERFLOW;
  const float uT_per_count = (sample->st2 & AK8963_ST2_BITM) ? AK8963_UT_PER_COUNT_16BIT
                                                             : AK8963_UT_PER_COUNT_14BIT;
  ak8963_scale(sample->counts, device->adjustment, uT_per_count, sample->field_uT);
  return MPU9250_OK;
}

void mpu9250_scale_inertial(Mpu9250Inertial* inertial) {
  const float mps2_per_count = MPU9250_STANDARD_GRAVITY / MPU9250_ACCEL_LSB_PER_G;
  const float radps_per_count = 3.14159265358979f / 180.0f / MPU9250_GYRO_LSB_PER_DPS;
  for (int axis = 0; axis < 3; ++axis) {
    inertial->accel_mps2[axis] = (float)inertial->accel_counts[axis] * mps2_per_count;
    inertial->gyro_radps[axis] = (float)inertial->gyro_counts[axis] * radps_per_count;
  }
}

Mpu9250Status mpu9250_read_inertial(Mpu9250* device, const I2cBus* bus,
                                    Mpu9250Inertial* inertial) {
  uint8_t bytes[14];
  const I2cStatus status = i2c_bus_read_registers(
      bus, device->imu_address, MPU9250_REG_ACCEL_XOUT_H, bytes, sizeof bytes);
  if (status != I2C_OK) {
    device->bus_status = status;
    return MPU9250_BUS_FAILED;
  }
  for (int axis = 0; axis < 3; ++axis) {
    /* Big-endian, high byte first; bytes 6 and 7 are the temperature. */
    inertial->accel_counts[axis] = (int16_t)(uint16_t)(((uint16_t)bytes[2 * axis] << 8) |
                                                       (uint16_t)bytes[2 * axis + 1]);
    inertial->gyro_counts[axis] =
        (int16_t)(uint16_t)(((uint16_t)bytes[8 + 2 * axis] << 8) |
                            (uint16_t)bytes[9 + 2 * axis]);
  }
  mpu9250_scale_inertial(inertial);
  return MPU9250_OK;
}

const char* mpu9250_status_name(Mpu9250Status status) {
  switch (status) {
    case MPU9250_OK:
      return "ok";
    case MPU9250_IMU_NOT_RESPONDING:
      return "MPU-9250 not responding";
    case MPU9250_IMU_WRONG_ID:
      return "MPU-9250 wrong WHO_AM_I";
    case MPU9250_MAG_NOT_RESPONDING:
      return "AK8963 not responding";
    case MPU9250_MAG_WRONG_ID:
      return "AK8963 wrong WIA";
    case MPU9250_MAG_MODE_FAILED:
      return "AK8963 mode not accepted";
    case MPU9250_NOT_READY:
      return "no new sample";
    case MPU9250_OVERFLOW:
      return "magnetic overflow";
    case MPU9250_BUS_FAILED:
      return "bus transfer failed";
  }
  return "unknown status";
}
