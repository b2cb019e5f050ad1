#include "led.h"

#include "lpc1768.h"

#define LED1_PORT 1u
#define LED1_BIT (1u << 18)

void led_init(void) {
  LPC_PCONP |= LPC_PCONP_PCGPIO;
  LPC_PINSEL3 &= ~(3u << 4); /* P1.18 bits 5:4 = 00: GPIO */
  LPC_FIO_CLR(LED1_PORT) = LED1_BIT;
  LPC_FIO_DIR(LED1_PORT) |= LED1_BIT;
}

void led_set(int on) {
  if (on) {
    LPC_FIO_SET(LED1_PORT) = LED1_BIT;
  } else {
    LPC_FIO_CLR(LED1_PORT) = LED1_BIT;
  }
}
