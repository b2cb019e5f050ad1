#include "uart0.h"

#include "lpc1768.h"

/* 512 bytes: ten 40-byte lines, 45 ms of output at 115200 baud, more than the ~110 ms
 * bring-up produces. A power of two so the indices wrap with a mask. */
#define UART0_RING_BYTES 512u

static char g_ring[UART0_RING_BYTES];
static uint32_t g_head; /* next byte to write, free-running */
static uint32_t g_tail; /* next byte to send, free-running */
static uint32_t g_dropped;

void uart0_init(uint32_t peripheral_hz, uint32_t baud) {
  LPC_PCONP |= LPC_PCONP_PCUART0;
  LPC_PINSEL0 =
      (LPC_PINSEL0 & ~(0xFu << 4)) | LPC_PINSEL_P0_2_TXD0 | LPC_PINSEL_P0_3_RXD0;
  uint32_t divisor = (peripheral_hz + 8u * baud) / (16u * baud);
  if (divisor == 0) divisor = 1;
  LPC_U0LCR = LPC_U0LCR_8N1 | LPC_U0LCR_DLAB;
  LPC_U0DLL = divisor & 0xFFu;
  LPC_U0DLM = (divisor >> 8) & 0xFFu;
  LPC_U0FDR = 0x10u; /* MULVAL = 1, DIVADDVAL = 0: fractional divider off */
  LPC_U0LCR = LPC_U0LCR_8N1;
  LPC_U0FCR = LPC_U0FCR_ENABLE_RESET;
  LPC_U0IER = 0; /* polled */
}

int uart0_write(const char* data, size_t length) {
  if (length > UART0_RING_BYTES - (g_head - g_tail)) {
    ++g_dropped;
    return 0;
  }
  for (size_t i = 0; i < length; ++i)
    g_ring[(g_head + i) & (UART0_RING_BYTES - 1u)] = data[i];
  g_head += (uint32_t)length;
  return 1;
}

void uart0_poll(void) {
  if ((LPC_U0LSR & LPC_U0LSR_THRE) == 0) return;
  /* THRE: the 16-byte FIFO is empty, so 16 bytes fit without checking again. */
  for (uint32_t i = 0; i < LPC_UART_FIFO_BYTES && g_tail != g_head; ++i) {
    LPC_U0THR = (uint8_t)g_ring[g_tail & (UART0_RING_BYTES - 1u)];
    ++g_tail;
  }
}

int uart0_read(void) {
  if ((LPC_U0LSR & LPC_U0LSR_RDR) == 0) return -1;
  return (int)(LPC_U0RBR & 0xFFu);
}

uint32_t uart0_dropped(void) { return g_dropped; }
