/* Reset and fault handlers for the MPS2 boards; the linker script puts the initial stack
 * pointer in word 0 of the vector table and `vectors` right after it. */
#include <stdint.h>

#include "semihost.h"

extern uint32_t _sidata[], _sdata[], _edata[], _sbss[], _ebss[];
int main(void);

void Reset_Handler(void) __attribute__((noreturn));
static void Fault_Handler(void);

void Reset_Handler(void)
{
#if defined(__ARM_FP)
    /* CPACR: full access to CP10 and CP11, the FPU, before any floating-point instruction
     * (they fault otherwise); this function itself does only integer work. */
    *(volatile uint32_t *)0xE000ED88u |= 0xFu << 20;
    __asm__ volatile ("dsb\n\tisb" ::: "memory");
#endif
    uint32_t *src = _sidata, *dst = _sdata;
    while (dst < _edata) *dst++ = *src++;
    for (dst = _sbss; dst < _ebss; ++dst) *dst = 0u;
    sh_exit(main() == 0);
}

static void Fault_Handler(void)
{
    sh_write0("fault\n");
    sh_exit(0);
}

/* NMI, HardFault, MemManage, BusFault, UsageFault, then the unused and system vectors. */
__attribute__((section(".vectors"), used))
static void (*const vectors[15])(void) = {
    Reset_Handler, Fault_Handler, Fault_Handler, Fault_Handler, Fault_Handler, Fault_Handler,
    0, 0, 0, 0, Fault_Handler, Fault_Handler, 0, Fault_Handler, Fault_Handler,
};
