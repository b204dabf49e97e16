/* Bare-metal start of the Cortex-M4F test programs (tests/mcu.rs): the vector table,
   and a reset handler that enables the FPU before any float instruction can run, copies
   .data from flash, and hands over to newlib's crt0 (`_start`, from rdimon.specs), which
   clears .bss, sets up semihosting I/O and calls main; main's return ends QEMU. */

#include <stdint.h>

extern uint32_t __etext, __data_start__, __data_end__, __StackTop;
extern void _start(void);

void Reset_Handler(void);
void Default_Handler(void);

void Reset_Handler(void) {
    /* CPACR: full access to CP10 and CP11, the single-precision FPU. */
    *(volatile uint32_t *)0xE000ED88u |= 0xFu << 20;
    __asm volatile("dsb\n\tisb");
    const uint32_t *src = &__etext;
    for (uint32_t *dst = &__data_start__; dst < &__data_end__;) {
        *dst++ = *src++;
    }
    _start();
    for (;;) {
    }
}

/* A fault stops here; QEMU's timeout in the test then reports the hang. */
void Default_Handler(void) {
    for (;;) {
    }
}

__attribute__((section(".isr_vector"), used)) static void (*const vectors[16])(void) = {
    (void (*)(void))(&__StackTop),
    Reset_Handler,
    Default_Handler, /* NMI */
    Default_Handler, /* HardFault */
    Default_Handler, /* MemManage */
    Default_Handler, /* BusFault */
    Default_Handler, /* UsageFault */
    0, 0, 0, 0,
    Default_Handler, /* SVC */
    Default_Handler, /* DebugMon */
    0,
    Default_Handler, /* PendSV */
    Default_Handler, /* SysTick */
};
