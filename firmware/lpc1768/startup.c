/* Vector table, reset handler and default handlers for the LPC1768 (Cortex-M3).
 *
 * The table holds the initial stack pointer, 15 system exception vectors and the 35
 * LPC176x interrupt vectors (UM10360 "Nested Vectored Interrupt Controller"). Entry 7
 * (offset 0x1C) is the boot ROM's checksum: the ROM only starts the user program when the
 * 32-bit sum of entries 0..7 is zero. It is left 0 here and set after linking by
 * firmware/tools/lpc_checksum.py. The word at 0x2FC is Code Read Protection; the linker
 * script places kCodeReadProtection there so code can never land on it by accident. */
#include <stdint.h>

typedef void (*Handler)(void);

extern uint32_t _sidata; /* start of .data's initial values in flash */
extern uint32_t _sdata, _edata, _sbss, _ebss, _estack;

int main(void);
void Reset_Handler(void);
void Default_Handler(void);

void Reset_Handler(void) {
  const uint32_t* source = &_sidata;
  for (uint32_t* word = &_sdata; word < &_edata; ++word) *word = *source++;
  for (uint32_t* word = &_sbss; word < &_ebss; ++word) *word = 0;
  main();
  for (;;) {
  }
}

/* An unexpected interrupt or fault stops here; a debugger shows where. */
void Default_Handler(void) {
  for (;;) {
  }
}

#define WEAK_HANDLER(name) void name(void) __attribute__((weak, alias("Default_Handler")))
WEAK_HANDLER(NMI_Handler);
WEAK_HANDLER(HardFault_Handler);
WEAK_HANDLER(MemManage_Handler);
WEAK_HANDLER(BusFault_Handler);
WEAK_HANDLER(UsageFault_Handler);
WEAK_HANDLER(SVC_Handler);
WEAK_HANDLER(DebugMon_Handler);
WEAK_HANDLER(PendSV_Handler);
WEAK_HANDLER(SysTick_Handler);

typedef struct {
  uint32_t* initial_stack;
  Handler vectors[50]; /* exceptions 1..15, then IRQ 0..34 */
} VectorTable;

/* 0xFFFFFFFF: no code read protection (any of 0x12345678, 0x87654321, 0x43218765 or
 * 0x4E697370 here would lock the part or disable ISP). */
__attribute__((section(".crp"), used)) const uint32_t kCodeReadProtection = 0xFFFFFFFFu;

__attribute__((section(".isr_vector"), used)) const VectorTable kVectorTable = {
    &_estack,
    {
        Reset_Handler, NMI_Handler, HardFault_Handler, MemManage_Handler,
        BusFault_Handler, UsageFault_Handler,
        0, /* 0x1C: boot ROM checksum, patched after linking */
        0, 0, 0, SVC_Handler, DebugMon_Handler, 0, PendSV_Handler, SysTick_Handler,
        /* IRQ 0..34 (WDT .. CAN activity): all unused, polled design. */
        /* clang-format off */
        Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler,
        Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler,
        Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler,
        Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler,
        Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler,
        Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler,
        Default_Handler, Default_Handler, Default_Handler, Default_Handler, Default_Handler,
        /* clang-format on */
    },
};
