/* I2C2 master on P0.10 (SDA2, mbed p28) / P0.11 (SCL2, mbed p27), polled, implementing
 * the I2cBus interface of firmware/sensors/i2c_bus.h.
 *
 * These are ordinary GPIO pads, so they are set to open drain with no internal pull:
 * the bus needs external pull-ups (most MPU-9250 breakouts carry 4.7k or 10k to VCC).
 * Every wait for the state-change flag SI has a timeout; a timeout sends STOP and returns
 * I2C_TIMEOUT. i2c2_recover() clocks nine SCL pulses as GPIO and then a STOP. */
#ifndef MAGCAL_FIRMWARE_I2C2_H_
#define MAGCAL_FIRMWARE_I2C2_H_

#include <stddef.h>
#include <stdint.h>

#include "i2c_bus.h"

typedef struct {
  /* Longest wait for one bus event, us. 1000: a byte takes 22.5 us at 400 kHz, so this
   * leaves room for clock stretching and still ends a stuck transfer quickly. */
  uint32_t timeout_us;
} I2c2;

/* Powers and configures I2C2 for bus_hz (400000: fast mode) at PCLK peripheral_hz. SCL
 * low takes 55 % of the period: fast mode needs low >= 1.3 us, high >= 0.6 us. */
void i2c2_init(I2c2* i2c, uint32_t peripheral_hz, uint32_t bus_hz);

I2cStatus i2c2_write(void* context, uint8_t address, const uint8_t* data, size_t length);
I2cStatus i2c2_write_read(void* context, uint8_t address, const uint8_t* tx,
                          size_t tx_length, uint8_t* rx, size_t rx_length);
I2cStatus i2c2_recover(void* context);

#endif /* MAGCAL_FIRMWARE_I2C2_H_ */
