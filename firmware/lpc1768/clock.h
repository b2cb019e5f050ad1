/* CPU clock: PLL0 to 96 MHz (UM10360 "Clocking and power control", PLL0 setup sequence).
 *
 * FCCO = 2 * M * FIN / N must lie in 275..550 MHz. From the mbed's 12 MHz crystal: M =
 * 12, N = 1, FCCO = 288 MHz, CCLK = FCCO / 3 = 96 MHz (and FCCO / 6 = 48 MHz would serve
 * USB). If the crystal does not start, the 4 MHz internal RC oscillator (+-1 %) feeds
 * PLL0 with M = 36 for the same 96 MHz. If PLL0 does not lock, the CPU runs from the IRC
 * at 4 MHz. Peripheral clocks for UART0 and I2C2 are CCLK / 4.
 */
#ifndef MAGCAL_FIRMWARE_CLOCK_H_
#define MAGCAL_FIRMWARE_CLOCK_H_

#include <stdint.h>

typedef enum {
  CLOCK_PLL_FROM_CRYSTAL = 0, /* 96 MHz from the 12 MHz crystal: the normal case */
  CLOCK_PLL_FROM_IRC,         /* 96 MHz from the internal RC: the crystal did not start */
  CLOCK_IRC_ONLY              /* 4 MHz: PLL0 did not lock */
} ClockSource;

typedef struct {
  ClockSource source;
  uint32_t cpu_hz;        /* CCLK, Hz */
  uint32_t peripheral_hz; /* PCLK of UART0 and I2C2, Hz */
} ClockInfo;

/* Sets up flash timing, PCLK dividers and PLL0. Each hardware wait is bounded. */
ClockInfo clock_init(void);

#endif /* MAGCAL_FIRMWARE_CLOCK_H_ */
