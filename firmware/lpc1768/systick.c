#include "systick.h"

#include "lpc1768.h"

static volatile uint32_t g_now_ms;
static uint32_t g_cycles_per_us = 4;

void SysTick_Handler(void);
void SysTick_Handler(void) { ++g_now_ms; }

void systick_init(uint32_t cpu_hz) {
  g_cycles_per_us = cpu_hz / 1000000u;
  if (g_cycles_per_us == 0) g_cycles_per_us = 1;
  CM3_DEMCR |= CM3_DEMCR_TRCENA;
  CM3_DWT_CYCCNT = 0;
  CM3_DWT_CTRL |= CM3_DWT_CTRL_CYCCNTENA;
  CM3_SYST_RVR = cpu_hz / 1000u - 1u; /* 95999 at 96 MHz: fits the 24-bit reload */
  CM3_SYST_CVR = 0;
  CM3_SYST_CSR = CM3_SYST_CSR_CLKSOURCE_CPU | CM3_SYST_CSR_TICKINT | CM3_SYST_CSR_ENABLE;
}

uint32_t systick_now_ms(void) { return g_now_ms; }

uint32_t systick_cycles(void) { return CM3_DWT_CYCCNT; }

uint32_t systick_cycles_per_us(void) { return g_cycles_per_us; }

void systick_delay_us(uint32_t us) {
  const uint32_t start = CM3_DWT_CYCCNT;
  const uint32_t cycles = us * g_cycles_per_us;
  while (CM3_DWT_CYCCNT - start < cycles) {
  }
}
