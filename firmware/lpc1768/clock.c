#include "clock.h"

#include "lpc1768.h"

/* Loop bounds for the hardware waits, in polls. At the 4 MHz reset clock a poll takes
 * about 1 us: the crystal gets ~100 ms to start (it needs ~1 ms), the PLL ~100 ms to lock
 * (it needs < 0.5 ms). */
enum { kOscillatorPolls = 100000, kPllLockPolls = 100000 };

static void pll0_feed(void) {
  LPC_PLL0FEED = 0xAAu;
  LPC_PLL0FEED = 0x55u;
}

ClockInfo clock_init(void) {
  ClockInfo info = {CLOCK_IRC_ONLY, 4000000u, 1000000u};

  /* 5 flash wait clocks before speeding up: FLASHTIM = 4 is rated to 100 MHz. The other
   * bits of FLASHCFG keep their reset value. */
  LPC_FLASHCFG =
      (LPC_FLASHCFG & ~LPC_FLASHCFG_FLASHTIM_MASK) | LPC_FLASHCFG_FLASHTIM_100MHZ;

  /* PCLK = CCLK / 4 for UART0 and I2C2; set before PLL0 connects. */
  LPC_PCLKSEL0 = (LPC_PCLKSEL0 & ~(3u << LPC_PCLKSEL0_UART0_SHIFT)) |
                 (LPC_PCLKSEL_CCLK_DIV4 << LPC_PCLKSEL0_UART0_SHIFT);
  LPC_PCLKSEL1 = (LPC_PCLKSEL1 & ~(3u << LPC_PCLKSEL1_I2C2_SHIFT)) |
                 (LPC_PCLKSEL_CCLK_DIV4 << LPC_PCLKSEL1_I2C2_SHIFT);

  /* Main oscillator, 1..20 MHz range (OSCRANGE = 0). */
  LPC_SCS = LPC_SCS_OSCEN;
  int crystal = 0;
  for (int i = 0; i < kOscillatorPolls; ++i) {
    if (LPC_SCS & LPC_SCS_OSCSTAT) {
      crystal = 1;
      break;
    }
  }

  /* The PLL0 setup sequence: disconnect, disable, select the source, configure, enable,
   * set the CPU divider, wait for lock, connect. */
  if (LPC_PLL0STAT & LPC_PLL0STAT_PLLC0) {
    LPC_PLL0CON = LPC_PLL0CON_PLLE0;
    pll0_feed();
  }
  LPC_PLL0CON = 0;
  pll0_feed();
  LPC_CCLKCFG = 0; /* CCLK = source while PLL0 is off */
  LPC_CLKSRCSEL = crystal ? LPC_CLKSRCSEL_MAIN_OSC : LPC_CLKSRCSEL_IRC;
  const uint32_t m = crystal ? 12u : 36u; /* 2 * 12 * 12 MHz = 2 * 36 * 4 MHz = 288 MHz */
  const uint32_t n = 1u;
  LPC_PLL0CFG = (m - 1u) | ((n - 1u) << 16);
  pll0_feed();
  LPC_PLL0CON = LPC_PLL0CON_PLLE0;
  pll0_feed();
  LPC_CCLKCFG = 2u; /* CCLK = FCCO / 3 = 96 MHz */

  int locked = 0;
  for (int i = 0; i < kPllLockPolls; ++i) {
    if (LPC_PLL0STAT & LPC_PLL0STAT_PLOCK0) {
      locked = 1;
      break;
    }
  }
  if (!locked) {
    LPC_PLL0CON = 0;
    pll0_feed();
    LPC_CCLKCFG = 0;
    LPC_CLKSRCSEL = LPC_CLKSRCSEL_IRC;
    return info;
  }
  LPC_PLL0CON = LPC_PLL0CON_PLLE0 | LPC_PLL0CON_PLLC0;
  pll0_feed();

  info.source = crystal ? CLOCK_PLL_FROM_CRYSTAL : CLOCK_PLL_FROM_IRC;
  info.cpu_hz = 96000000u;
  info.peripheral_hz = info.cpu_hz / 4u;
  return info;
}
