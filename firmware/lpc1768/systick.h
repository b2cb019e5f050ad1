/* Time: a 1 kHz SysTick interrupt counts milliseconds (the sample clock); the DWT cycle
 * counter gives microsecond delays and bus timeouts. */
#ifndef MAGCAL_FIRMWARE_SYSTICK_H_
#define MAGCAL_FIRMWARE_SYSTICK_H_

#include <stdint.h>

/* Starts the 1 ms tick and the cycle counter for a CPU clock of cpu_hz. */
void systick_init(uint32_t cpu_hz);

/* Milliseconds since systick_init; wraps after 49 days. */
uint32_t systick_now_ms(void);

/* CPU cycles (wraps every 44 s at 96 MHz) and cycles per microsecond. */
uint32_t systick_cycles(void);
uint32_t systick_cycles_per_us(void);

/* Busy waits at least `us` microseconds. */
void systick_delay_us(uint32_t us);

#endif /* MAGCAL_FIRMWARE_SYSTICK_H_ */
