/* MPU-9250 bring-up and the AK8963 magnetometer inside it, on an abstract I2C bus.
 *
 * Hardware independent: compiles on the host and is tested against a simulated bus.
 * Register addresses from the InvenSense "MPU-9250 Register Map and Descriptions"
 * (RM-MPU- 9250A-00) and the AKM AK8963 datasheet.
 *
 * Bring-up (mpu9250_init), in this order:
 *   1. MPU-9250 WHO_AM_I (0x75) must be 0x71 (MPU-9250) or 0x73 (MPU-9255).
 *   2. PWR_MGMT_1 (0x6B) = 0x80 (H_RESET), wait reset_delay_ms.
 *   3. PWR_MGMT_1 = 0x01 (CLKSEL = 1: PLL when ready, else the internal oscillator).
 *   4. USER_CTRL (0x6A) = 0x00 (I2C_MST_EN off: bypass only works with the master off).
 *   5. INT_PIN_CFG (0x37) = 0x02 (BYPASS_EN): the AK8963 now answers at 0x0C.
 *   5a. The accelerometer and gyroscope: SMPLRT_DIV (0x19) = 9 (1 kHz / (1 + 9) = 100
 * Hz), CONFIG (0x1A) = 0x03 (DLPF_CFG = 3: gyroscope bandwidth 41 Hz), GYRO_CONFIG (0x1B)
 * = 0x08 (GYRO_FS_SEL = 1: +-500 deg/s, 65.5 LSB per deg/s), ACCEL_CONFIG (0x1C) = 0x08
 * (ACCEL_FS_SEL = 1: +-4 g, 8192 LSB per g), ACCEL_CONFIG2 (0x1D) = 0x03 (A_DLPFCFG = 3:
 * accelerometer bandwidth 44.8 Hz). Both filters are below the 50 Hz Nyquist rate of the
 * 100 Hz samples.
 *   6. AK8963 WIA (0x00) must be 0x48.
 *   7. CNTL1 (0x0A) = 0x00 power-down, wait; = 0x0F fuse-ROM access, wait; read
 * ASAX..ASAZ (0x10..0x12); = 0x00 power-down, wait; = 0x16 (BIT = 1: 16-bit output, MODE
 * = 0110: continuous measurement mode 2, 100 Hz), wait; read CNTL1 back, must be 0x16.
 *   The AK8963 needs 100 us in power-down between two modes; each wait is mode_delay_ms.
 *
 * Per sample (mpu9250_read_magnetometer): read ST1 (0x02); if DRDY (bit 0) is clear there
 * is no new sample. Otherwise read HXL..HZH and ST2 (0x03..0x09) in one burst: reading
 * ST2 ends the read and releases the AK8963's data protection. ST2.HOFL (bit 3) marks a
 * magnetic overflow (|X|+|Y|+|Z| >= 4912 uT): the sample is wrong and is dropped.
 *
 * Scaling: H_adj = H * ((ASA - 128) / 256 + 1) counts, times 0.15 uT per count in 16-bit
 * mode (0.6 uT in 14-bit mode, reported by ST2.BITM = 0).
 *
 * Per sample, the accelerometer and gyroscope (mpu9250_read_inertial): ACCEL_XOUT_H..
 * GYRO_ZOUT_L (0x3B..0x48) in one burst, big-endian int16: accelerometer X, Y, Z, the
 * temperature, gyroscope X, Y, Z. Scaled by the ranges above to m/s^2 (g = 9.80665) and
 * rad/s, in the MPU-9250's accelerometer frame.
 *
 * Axes: the magnetometer values are in the AK8963's own frame, which is not the
 * accelerometer's: AK8963 X = accel Y, AK8963 Y = accel X, AK8963 Z = -accel Z
 * (docs/firmware.md).
 */
#ifndef MAGCAL_FIRMWARE_MPU9250_H_
#define MAGCAL_FIRMWARE_MPU9250_H_

#include <stdint.h>

#include "i2c_bus.h"

#ifdef __cplusplus
extern "C" {
#endif

/* MPU-9250 registers and values. */
#define MPU9250_ADDRESS_AD0_LOW 0x68
#define MPU9250_ADDRESS_AD0_HIGH 0x69
#define MPU9250_REG_INT_PIN_CFG 0x37
#define MPU9250_INT_PIN_CFG_BYPASS_EN 0x02
#define MPU9250_REG_USER_CTRL 0x6A
#define MPU9250_USER_CTRL_I2C_MST_EN 0x20
#define MPU9250_REG_PWR_MGMT_1 0x6B
#define MPU9250_PWR_MGMT_1_H_RESET 0x80
#define MPU9250_PWR_MGMT_1_CLKSEL_AUTO 0x01
#define MPU9250_REG_WHO_AM_I 0x75
#define MPU9250_WHO_AM_I_MPU9250 0x71
#define MPU9250_WHO_AM_I_MPU9255 0x73
#define MPU9250_REG_SMPLRT_DIV 0x19
#define MPU9250_SMPLRT_DIV_100HZ 9
#define MPU9250_REG_CONFIG 0x1A
#define MPU9250_CONFIG_DLPF_41HZ 0x03
#define MPU9250_REG_GYRO_CONFIG 0x1B
#define MPU9250_GYRO_CONFIG_500DPS 0x08
#define MPU9250_REG_ACCEL_CONFIG 0x1C
#define MPU9250_ACCEL_CONFIG_4G 0x08
#define MPU9250_REG_ACCEL_CONFIG2 0x1D
#define MPU9250_ACCEL_CONFIG2_DLPF_45HZ 0x03
#define MPU9250_REG_ACCEL_XOUT_H 0x3B /* 14 bytes: accel X..Z, TEMP, gyro X..Z */

/* The ranges set at bring-up: 8192 LSB per g at +-4 g, 65.5 LSB per deg/s at +-500
 * deg/s (MPU-9250 product specification, tables 1 and 2). */
#define MPU9250_ACCEL_LSB_PER_G 8192.0f
#define MPU9250_GYRO_LSB_PER_DPS 65.5f
#define MPU9250_STANDARD_GRAVITY 9.80665f

/* AK8963 registers and values. */
#define AK8963_ADDRESS 0x0C
#define AK8963_REG_WIA 0x00
#define AK8963_WIA_VALUE 0x48
#define AK8963_REG_ST1 0x02
#define AK8963_ST1_DRDY 0x01
#define AK8963_ST1_DOR 0x02
#define AK8963_REG_HXL 0x03 /* HXL, HXH, HYL, HYH, HZL, HZH: little-endian int16 */
#define AK8963_REG_ST2 0x09
#define AK8963_ST2_HOFL 0x08
#define AK8963_ST2_BITM 0x10
#define AK8963_REG_CNTL1 0x0A
#define AK8963_CNTL1_POWER_DOWN 0x00
#define AK8963_CNTL1_FUSE_ROM 0x0F
#define AK8963_CNTL1_CONTINUOUS2_16BIT 0x16
#define AK8963_REG_ASAX 0x10 /* ASAX, ASAY, ASAZ */

/* uT per count: 16-bit output 0.15, 14-bit output 0.6 (AK8963 datasheet, sensitivity). */
#define AK8963_UT_PER_COUNT_16BIT 0.15f
#define AK8963_UT_PER_COUNT_14BIT 0.6f

typedef struct {
  /* 7-bit address of the MPU-9250: 0x68 with AD0 low, as on most breakouts. */
  uint8_t imu_address;
  /* ms to wait after H_RESET. 100: the register map's start-up time is 100 ms at most. */
  uint32_t reset_delay_ms;
  /* ms to wait after each AK8963 mode change. 1: the datasheet asks for 100 us; 1 ms is
   * the tick of our clock. */
  uint32_t mode_delay_ms;
} Mpu9250Settings;

extern const Mpu9250Settings kDefaultMpu9250Settings;

typedef enum {
  MPU9250_OK = 0,
  MPU9250_IMU_NOT_RESPONDING, /* bring-up: the MPU-9250 bus transfer failed */
  MPU9250_IMU_WRONG_ID,       /* bring-up: WHO_AM_I is neither 0x71 nor 0x73 */
  MPU9250_MAG_NOT_RESPONDING, /* bring-up: no AK8963 at 0x0C after BYPASS_EN */
  MPU9250_MAG_WRONG_ID,       /* bring-up: WIA is not 0x48 */
  MPU9250_MAG_MODE_FAILED,    /* bring-up: CNTL1 did not read back as 0x16 */
  MPU9250_NOT_READY,          /* read: ST1.DRDY clear, no new sample yet */
  MPU9250_OVERFLOW,           /* read: ST2.HOFL set, the sample was dropped */
  MPU9250_BUS_FAILED          /* read: the bus transfer failed */
} Mpu9250Status;

typedef struct {
  uint8_t imu_address;  /* the MPU-9250's 7-bit address (from the settings) */
  uint8_t who_am_i;     /* WHO_AM_I read at bring-up (0x71 or 0x73 when good) */
  uint8_t wia;          /* AK8963 WIA read at bring-up (0x48 when good) */
  uint8_t cntl1;        /* CNTL1 read back at the end of bring-up */
  uint8_t asa[3];       /* fuse-ROM ASAX, ASAY, ASAZ, raw */
  float adjustment[3];  /* (ASA - 128) / 256 + 1 per axis, dimensionless */
  I2cStatus bus_status; /* status of the last failed transfer, I2C_OK if none */
} Mpu9250;

typedef struct {
  int16_t counts[3]; /* HX, HY, HZ as read, counts, AK8963 frame */
  float field_uT[3]; /* sensitivity-adjusted field, uT, AK8963 frame */
  uint8_t st1;       /* ST1 as read */
  uint8_t st2;       /* ST2 as read */
} Mpu9250Sample;

typedef struct {
  int16_t accel_counts[3]; /* ACCEL_XOUT..ZOUT as read, accelerometer frame */
  int16_t gyro_counts[3];  /* GYRO_XOUT..ZOUT as read, accelerometer frame */
  float accel_mps2[3];     /* specific force, m/s^2, accelerometer frame */
  float gyro_radps[3];     /* angular rate, rad/s, accelerometer frame */
} Mpu9250Inertial;

/* Brings up the MPU-9250 and its AK8963 (sequence above). On failure returns which step
 * failed; device->who_am_i / wia / bus_status say why. Blocks for about
 * reset_delay_ms + 4 * mode_delay_ms plus the transfers. */
Mpu9250Status mpu9250_init(Mpu9250* device, const I2cBus* bus,
                           const Mpu9250Settings* settings);

/* Reads one sample if ST1.DRDY is set. Returns MPU9250_OK and fills *sample, or
 * MPU9250_NOT_READY, MPU9250_OVERFLOW (sample->counts/st2 filled, field not), or
 * MPU9250_BUS_FAILED (device->bus_status says how). */
Mpu9250Status mpu9250_read_magnetometer(Mpu9250* device, const I2cBus* bus,
                                        Mpu9250Sample* sample);

/* Reads the accelerometer and gyroscope (one burst of 14 bytes from 0x3B). Returns
 * MPU9250_OK and fills *inertial, or MPU9250_BUS_FAILED (device->bus_status says how).
 * The registers always hold the latest 100 Hz sample: there is no data-ready to wait
 * for. */
Mpu9250Status mpu9250_read_inertial(Mpu9250* device, const I2cBus* bus,
                                    Mpu9250Inertial* inertial);

/* counts / 8192 g in m/s^2, and counts / 65.5 deg/s in rad/s, per axis. */
void mpu9250_scale_inertial(Mpu9250Inertial* inertial);

/* The datasheet's sensitivity adjustment factor (ASA - 128) / 256 + 1. */
float ak8963_adjustment(uint8_t asa);

/* counts * adjustment * uT_per_count for each axis, in uT. */
void ak8963_scale(const int16_t counts[3], const float adjustment[3], float uT_per_count,
                  float field_uT[3]);

/* A short name, e.g. "MPU-9250 wrong WHO_AM_I". */
const char* mpu9250_status_name(Mpu9250Status status);

#ifdef __cplusplus
}
#endif

#endif /* MAGCAL_FIRMWARE_MPU9250_H_ */
