#include "i2c2.h"

#include "lpc1768.h"
#include "systick.h"

#define SDA2_BIT (1u << 10) /* P0.10 */
#define SCL2_BIT (1u << 11) /* P0.11 */

static uint32_t g_scll;
static uint32_t g_sclh;

static void i2c2_enable(void) {
  LPC_I2C2CONCLR = LPC_I2CON_AA | LPC_I2CON_SI | LPC_I2CON_STA | LPC_I2CON_I2EN;
  LPC_I2C2SCLL = g_scll;
  LPC_I2C2SCLH = g_sclh;
  LPC_I2C2CONSET = LPC_I2CON_I2EN;
}

void i2c2_init(I2c2* i2c, uint32_t peripheral_hz, uint32_t bus_hz) {
  (void)i2c;
  LPC_PCONP |= LPC_PCONP_PCI2C2;
  LPC_PINSEL0 = (LPC_PINSEL0 & ~LPC_PINSEL_P0_10_11_MASK) | LPC_PINSEL_P0_10_SDA2 |
                LPC_PINSEL_P0_11_SCL2;
  LPC_PINMODE0 = (LPC_PINMODE0 & ~(0xFu << 20)) | (LPC_PINMODE_NO_PULL << 20) |
                 (LPC_PINMODE_NO_PULL << 22);
  LPC_PINMODE_OD0 |= SDA2_BIT | SCL2_BIT;
  /* bus rate = PCLK / (SCLH + SCLL): 24 MHz / (27 + 33) = 400 kHz. */
  uint32_t period = peripheral_hz / bus_hz;
  if (period < 8) period = 8; /* the counters need at least 4 each */
  g_scll = (period * 55u + 50u) / 100u;
  g_sclh = period - g_scll;
  i2c2_enable();
}

/* Waits for SI. 1 when set, 0 on timeout. */
static int wait_event(const I2c2* i2c) {
  const uint32_t start = systick_cycles();
  const uint32_t limit = i2c->timeout_us * systick_cycles_per_us();
  while ((LPC_I2C2CONSET & LPC_I2CON_SI) == 0) {
    if (systick_cycles() - start > limit) return 0;
  }
  return 1;
}

/* Sends STOP and waits (bounded) for the hardware to finish it. */
static void send_stop(const I2c2* i2c) {
  LPC_I2C2CONSET = LPC_I2CON_STO;
  LPC_I2C2CONCLR = LPC_I2CON_SI | LPC_I2CON_STA;
  const uint32_t start = systick_cycles();
  const uint32_t limit = i2c->timeout_us * systick_cycles_per_us();
  while (LPC_I2C2CONSET & LPC_I2CON_STO) {
    if (systick_cycles() - start > limit) break;
  }
}

/* Ends a transfer with STOP and maps the failing status to an I2cStatus. */
static I2cStatus fail(const I2c2* i2c, uint32_t status, int timed_out) {
  send_stop(i2c);
  if (timed_out) return I2C_TIMEOUT;
  switch (status) {
    case LPC_I2STAT_SLA_W_NACK:
    case LPC_I2STAT_SLA_R_NACK:
      return I2C_NACK_ADDRESS;
    case LPC_I2STAT_DATA_W_NACK:
      return I2C_NACK_DATA;
    default:
      return I2C_BUS_ERROR; /* 0x00 bus error, 0x38 arbitration lost, anything else */
  }
}

/* Issues START (or repeated START), then the address byte. expect_start is 0x08 or 0x10.
 */
static I2cStatus send_address(const I2c2* i2c, uint8_t address_byte,
                              uint32_t expect_start, uint32_t expect_ack) {
  LPC_I2C2CONSET = LPC_I2CON_STA;
  LPC_I2C2CONCLR = LPC_I2CON_SI;
  if (!wait_event(i2c)) return fail(i2c, 0, 1);
  uint32_t status = LPC_I2C2STAT;
  if (status != expect_start) return fail(i2c, status, 0);
  LPC_I2C2DAT = address_byte;
  LPC_I2C2CONCLR = LPC_I2CON_STA | LPC_I2CON_SI;
  if (!wait_event(i2c)) return fail(i2c, 0, 1);
  status = LPC_I2C2STAT;
  if (status != expect_ack) return fail(i2c, status, 0);
  return I2C_OK;
}

static I2cStatus send_bytes(const I2c2* i2c, const uint8_t* data, size_t length) {
  for (size_t i = 0; i < length; ++i) {
    LPC_I2C2DAT = data[i];
    LPC_I2C2CONCLR = LPC_I2CON_SI;
    if (!wait_event(i2c)) return fail(i2c, 0, 1);
    const uint32_t status = LPC_I2C2STAT;
    if (status != LPC_I2STAT_DATA_W_ACK) return fail(i2c, status, 0);
  }
  return I2C_OK;
}

I2cStatus i2c2_write(void* context, uint8_t address, const uint8_t* data, size_t length) {
  const I2c2* i2c = (const I2c2*)context;
  I2cStatus result =
      send_address(i2c, (uint8_t)(address << 1), LPC_I2STAT_START, LPC_I2STAT_SLA_W_ACK);
  if (result != I2C_OK) return result;
  result = send_bytes(i2c, data, length);
  if (result != I2C_OK) return result;
  send_stop(i2c);
  return I2C_OK;
}

I2cStatus i2c2_write_read(void* context, uint8_t address, const uint8_t* tx,
                          size_t tx_length, uint8_t* rx, size_t rx_length) {
  const I2c2* i2c = (const I2c2*)context;
  I2cStatus result =
      send_address(i2c, (uint8_t)(address << 1), LPC_I2STAT_START, LPC_I2STAT_SLA_W_ACK);
  if (result != I2C_OK) return result;
  result = send_bytes(i2c, tx, tx_length);
  if (result != I2C_OK) return result;
  if (rx_length == 0) {
    send_stop(i2c);
    return I2C_OK;
  }
  result = send_address(i2c, (uint8_t)((address << 1) | 1u), LPC_I2STAT_REPEATED_START,
                        LPC_I2STAT_SLA_R_ACK);
  if (result != I2C_OK) return result;
  for (size_t i = 0; i < rx_length; ++i) {
    const int last = i + 1 == rx_length;
    if (last) {
      LPC_I2C2CONCLR = LPC_I2CON_AA; /* NACK the last byte */
    } else {
      LPC_I2C2CONSET = LPC_I2CON_AA;
    }
    LPC_I2C2CONCLR = LPC_I2CON_SI;
    if (!wait_event(i2c)) return fail(i2c, 0, 1);
    const uint32_t status = LPC_I2C2STAT;
    if (status != (last ? LPC_I2STAT_DATA_R_NACK : LPC_I2STAT_DATA_R_ACK)) {
      return fail(i2c, status, 0);
    }
    rx[i] = (uint8_t)LPC_I2C2DAT;
  }
  send_stop(i2c);
  return I2C_OK;
}

I2cStatus i2c2_recover(void* context) {
  (void)context;
  const uint32_t half_period_us = 5; /* 100 kHz: slow enough for any slave */
  LPC_I2C2CONCLR = LPC_I2CON_I2EN;
  /* Open-drain GPIO: SET releases the line (pull-up takes it high), CLR drives it low. */
  LPC_FIO_SET(0) = SDA2_BIT | SCL2_BIT;
  LPC_FIO_DIR(0) = (LPC_FIO_DIR(0) | SCL2_BIT) & ~SDA2_BIT;
  LPC_PINSEL0 &= ~LPC_PINSEL_P0_10_11_MASK;
  systick_delay_us(half_period_us);
  /* Nine clocks: a slave stuck mid-byte shifts out its remaining bits and the ACK slot.
   */
  for (int pulse = 0; pulse < 9; ++pulse) {
    LPC_FIO_CLR(0) = SCL2_BIT;
    systick_delay_us(half_period_us);
    LPC_FIO_SET(0) = SCL2_BIT;
    systick_delay_us(half_period_us);
  }
  /* STOP: SDA rises while SCL is high. */
  LPC_FIO_CLR(0) = SCL2_BIT;
  systick_delay_us(half_period_us);
  LPC_FIO_CLR(0) = SDA2_BIT;
  LPC_FIO_DIR(0) |= SDA2_BIT;
  systick_delay_us(half_period_us);
  LPC_FIO_SET(0) = SCL2_BIT;
  systick_delay_us(half_period_us);
  LPC_FIO_SET(0) = SDA2_BIT;
  systick_delay_us(half_period_us);
  LPC_FIO_DIR(0) &= ~(SDA2_BIT | SCL2_BIT);
  systick_delay_us(half_period_us);
  const int sda_high = (LPC_FIO_PIN(0) & SDA2_BIT) != 0;
  const int scl_high = (LPC_FIO_PIN(0) & SCL2_BIT) != 0;
  LPC_PINSEL0 = (LPC_PINSEL0 & ~LPC_PINSEL_P0_10_11_MASK) | LPC_PINSEL_P0_10_SDA2 |
                LPC_PINSEL_P0_11_SCL2;
  i2c2_enable();
  return (sda_high && scl_high) ? I2C_OK : I2C_TIMEOUT;
}
