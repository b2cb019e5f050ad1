/* The LPC1768 registers this firmware uses, written from the NXP LPC176x/5x user manual
 * UM10360 (section names below refer to it). Cortex-M3 core
 * registers (SysTick, DWT, DEMCR) are from the ARMv7-M Architecture Reference Manual.
 * Only what the firmware touches is defined. */
#ifndef MAGCAL_FIRMWARE_LPC1768_H_
#define MAGCAL_FIRMWARE_LPC1768_H_

#include <stdint.h>

#define LPC_REG(address) (*(volatile uint32_t*)(address))

/* System control block, base 0x400F C000. */
#define LPC_FLASHCFG LPC_REG(0x400FC000u) /* flash accelerator */
#define LPC_FLASHCFG_FLASHTIM_SHIFT 12u   /* bits 15:12: flash access time - 1 clocks */
#define LPC_FLASHCFG_FLASHTIM_MASK (0xFu << 12)
#define LPC_FLASHCFG_FLASHTIM_100MHZ (4u << 12) /* 5 CPU clocks: up to 100 MHz */
#define LPC_PLL0CON LPC_REG(0x400FC080u)
#define LPC_PLL0CON_PLLE0 (1u << 0)
#define LPC_PLL0CON_PLLC0 (1u << 1)
#define LPC_PLL0CFG LPC_REG(0x400FC084u) /* MSEL0 bits 14:0, NSEL0 bits 23:16 */
#define LPC_PLL0STAT LPC_REG(0x400FC088u)
#define LPC_PLL0STAT_PLLE0 (1u << 24)
#define LPC_PLL0STAT_PLLC0 (1u << 25)
#define LPC_PLL0STAT_PLOCK0 (1u << 26)
#define LPC_PLL0FEED LPC_REG(0x400FC08Cu) /* write 0xAA then 0x55 */
#define LPC_PCONP LPC_REG(0x400FC0C4u)
#define LPC_PCONP_PCUART0 (1u << 3)
#define LPC_PCONP_PCGPIO (1u << 15)
#define LPC_PCONP_PCI2C2 (1u << 26)
#define LPC_CCLKCFG LPC_REG(0x400FC104u) /* CCLK = pllclk / (CCLKSEL + 1) */
#define LPC_CLKSRCSEL LPC_REG(0x400FC10Cu)
#define LPC_CLKSRCSEL_IRC 0u
#define LPC_CLKSRCSEL_MAIN_OSC 1u
#define LPC_SCS LPC_REG(0x400FC1A0u)
#define LPC_SCS_OSCRANGE (1u << 4) /* 0: main oscillator 1..20 MHz */
#define LPC_SCS_OSCEN (1u << 5)
#define LPC_SCS_OSCSTAT (1u << 6)
#define LPC_PCLKSEL0 LPC_REG(0x400FC1A8u) /* UART0 bits 7:6 */
#define LPC_PCLKSEL0_UART0_SHIFT 6u
#define LPC_PCLKSEL1 LPC_REG(0x400FC1ACu) /* I2C2 bits 21:20 */
#define LPC_PCLKSEL1_I2C2_SHIFT 20u
#define LPC_PCLKSEL_CCLK_DIV4 0u /* 00 = CCLK/4 */

/* Pin connect block, base 0x4002 C000. */
#define LPC_PINSEL0 LPC_REG(0x4002C000u) /* P0.0..P0.15, two bits each */
#define LPC_PINSEL3 LPC_REG(0x4002C00Cu) /* P1.16..P1.31 */
#define LPC_PINMODE0 LPC_REG(0x4002C040u)
#define LPC_PINMODE_OD0 LPC_REG(0x4002C068u) /* 1 = open drain */
#define LPC_PINMODE_NO_PULL 2u               /* 10: neither pull-up nor pull-down */
#define LPC_PINSEL_P0_2_TXD0 (1u << 4)       /* bits 5:4 = 01 */
#define LPC_PINSEL_P0_3_RXD0 (1u << 6)       /* bits 7:6 = 01 */
#define LPC_PINSEL_P0_10_SDA2 (2u << 20)     /* bits 21:20 = 10 */
#define LPC_PINSEL_P0_11_SCL2 (2u << 22)     /* bits 23:22 = 10 */
#define LPC_PINSEL_P0_10_11_MASK (0xFu << 20)

/* Fast GPIO, base 0x2009 C000, 0x20 per port. */
#define LPC_FIO_DIR(port) LPC_REG(0x2009C000u + 0x20u * (port) + 0x00u)
#define LPC_FIO_PIN(port) LPC_REG(0x2009C000u + 0x20u * (port) + 0x14u)
#define LPC_FIO_SET(port) LPC_REG(0x2009C000u + 0x20u * (port) + 0x18u)
#define LPC_FIO_CLR(port) LPC_REG(0x2009C000u + 0x20u * (port) + 0x1Cu)

/* UART0, base 0x4000 C000. */
#define LPC_U0RBR LPC_REG(0x4000C000u) /* DLAB = 0, read */
#define LPC_U0THR LPC_REG(0x4000C000u) /* DLAB = 0, write */
#define LPC_U0DLL LPC_REG(0x4000C000u) /* DLAB = 1 */
#define LPC_U0DLM LPC_REG(0x4000C004u) /* DLAB = 1 */
#define LPC_U0IER LPC_REG(0x4000C004u) /* DLAB = 0 */
#define LPC_U0FCR LPC_REG(0x4000C008u) /* write only */
#define LPC_U0FCR_ENABLE_RESET 0x07u   /* FIFOs on, both reset */
#define LPC_U0LCR LPC_REG(0x4000C00Cu)
#define LPC_U0LCR_8N1 0x03u
#define LPC_U0LCR_DLAB 0x80u
#define LPC_U0LSR LPC_REG(0x4000C014u)
#define LPC_U0LSR_RDR (1u << 0)        /* receive data ready */
#define LPC_U0LSR_THRE (1u << 5)       /* TX FIFO empty */
#define LPC_U0FDR LPC_REG(0x4000C028u) /* DIVADDVAL bits 3:0, MULVAL bits 7:4 */
#define LPC_UART_FIFO_BYTES 16u

/* I2C2, base 0x400A 0000. */
#define LPC_I2C2CONSET LPC_REG(0x400A0000u)
#define LPC_I2C2STAT LPC_REG(0x400A0004u)
#define LPC_I2C2DAT LPC_REG(0x400A0008u)
#define LPC_I2C2SCLH LPC_REG(0x400A0010u)
#define LPC_I2C2SCLL LPC_REG(0x400A0014u)
#define LPC_I2C2CONCLR LPC_REG(0x400A0018u)
#define LPC_I2CON_AA (1u << 2)   /* assert acknowledge */
#define LPC_I2CON_SI (1u << 3)   /* state change interrupt flag */
#define LPC_I2CON_STO (1u << 4)  /* STOP (set only) */
#define LPC_I2CON_STA (1u << 5)  /* START */
#define LPC_I2CON_I2EN (1u << 6) /* interface enable */
/* Master transmitter / receiver status codes (I2STAT). */
#define LPC_I2STAT_BUS_ERROR 0x00u
#define LPC_I2STAT_START 0x08u
#define LPC_I2STAT_REPEATED_START 0x10u
#define LPC_I2STAT_SLA_W_ACK 0x18u
#define LPC_I2STAT_SLA_W_NACK 0x20u
#define LPC_I2STAT_DATA_W_ACK 0x28u
#define LPC_I2STAT_DATA_W_NACK 0x30u
#define LPC_I2STAT_ARBITRATION_LOST 0x38u
#define LPC_I2STAT_SLA_R_ACK 0x40u
#define LPC_I2STAT_SLA_R_NACK 0x48u
#define LPC_I2STAT_DATA_R_ACK 0x50u
#define LPC_I2STAT_DATA_R_NACK 0x58u

/* Cortex-M3 core. */
#define CM3_SYST_CSR LPC_REG(0xE000E010u) /* SysTick control and status */
#define CM3_SYST_CSR_ENABLE (1u << 0)
#define CM3_SYST_CSR_TICKINT (1u << 1)
#define CM3_SYST_CSR_CLKSOURCE_CPU (1u << 2)
#define CM3_SYST_RVR LPC_REG(0xE000E014u) /* reload value, 24 bits */
#define CM3_SYST_CVR LPC_REG(0xE000E018u) /* current value */
#define CM3_DEMCR LPC_REG(0xE000EDFCu)
#define CM3_DEMCR_TRCENA (1u << 24)
#define CM3_DWT_CTRL LPC_REG(0xE0001000u)
#define CM3_DWT_CTRL_CYCCNTENA (1u << 0)
#define CM3_DWT_CYCCNT LPC_REG(0xE0001004u)

#endif /* MAGCAL_FIRMWARE_LPC1768_H_ */
