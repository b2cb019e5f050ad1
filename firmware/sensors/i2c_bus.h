/* An abstract I2C master: the sensor driver talks to this, never to registers.
 *
 * The LPC1768 firmware implements it on I2C2 (firmware/lpc1768/i2c2.c); the host tests
 * implement it with a simulated MPU-9250/AK8963 (tests/firmware/sim_mpu9250.h). Addresses
 * are 7-bit. Every function returns within a bounded time: a hardware implementation puts
 * a timeout on each bus wait and reports I2C_TIMEOUT instead of blocking.
 */
#ifndef MAGCAL_FIRMWARE_I2C_BUS_H_
#define MAGCAL_FIRMWARE_I2C_BUS_H_

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef enum {
  I2C_OK = 0,
  I2C_NACK_ADDRESS, /* nobody acknowledged the address: device missing or miswired */
  I2C_NACK_DATA,    /* the device refused a byte */
  I2C_TIMEOUT,      /* a bus wait ran out: stuck SDA/SCL, no pull-ups, dead peripheral */
  I2C_BUS_ERROR     /* arbitration lost or an illegal START/STOP seen on the bus */
} I2cStatus;

typedef struct {
  /* START, address+W, `length` bytes, STOP. */
  I2cStatus (*write)(void* context, uint8_t address, const uint8_t* data, size_t length);
  /* START, address+W, tx bytes, repeated START, address+R, rx_length bytes (the last one
   * NACKed), STOP. */
  I2cStatus (*write_read)(void* context, uint8_t address, const uint8_t* tx,
                          size_t tx_length, uint8_t* rx, size_t rx_length);
  /* Frees a slave that holds SDA low after a reset mid-transfer: nine SCL pulses driven
   * as GPIO, then a STOP. I2C_OK when SDA reads high afterwards, I2C_TIMEOUT if not. */
  I2cStatus (*recover)(void* context);
  /* Waits at least `ms` milliseconds (sensor reset and mode-change times). */
  void (*delay_ms)(void* context, uint32_t ms);
  void* context;
} I2cBus;

/* Writes one 8-bit register: {reg, value} in one transaction. */
I2cStatus i2c_bus_write_register(const I2cBus* bus, uint8_t address, uint8_t reg,
                                 uint8_t value);

/* Reads `count` consecutive registers starting at `first_reg` (auto-increment). */
I2cStatus i2c_bus_read_registers(const I2cBus* bus, uint8_t address, uint8_t first_reg,
                                 uint8_t* values, size_t count);

/* A short name, e.g. "no ACK from the address". */
const char* i2c_status_name(I2cStatus status);

#ifdef __cplusplus
}
#endif

#endif /* MAGCAL_FIRMWARE_I2C_BUS_H_ */
