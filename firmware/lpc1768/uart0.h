/* UART0 on P0.2 (TXD0) / P0.3 (RXD0): the mbed interface chip's USB serial port.
 * 8N1. Transmission goes through a ring buffer drained by uart0_poll(), so the main loop
 * never waits on the serial port; a line that does not fit is dropped and counted. */
#ifndef MAGCAL_FIRMWARE_UART0_H_
#define MAGCAL_FIRMWARE_UART0_H_

#include <stddef.h>
#include <stdint.h>

/* baud = PCLK / (16 * divisor), divisor rounded to nearest: at PCLK 24 MHz, 115200 baud
 * gets divisor 13, 115385 baud, +0.16 %. */
void uart0_init(uint32_t peripheral_hz, uint32_t baud);

/* Queues `length` bytes whole, or none if the ring has no room (returns 0). */
int uart0_write(const char* data, size_t length);

/* Moves queued bytes into the hardware FIFO when it is empty. Never waits. */
void uart0_poll(void);

/* The next received byte, or -1 if none. */
int uart0_read(void);

/* Lines dropped because the ring was full. */
uint32_t uart0_dropped(void);

#endif /* MAGCAL_FIRMWARE_UART0_H_ */
