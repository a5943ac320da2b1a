/* Arm semihosting on M profile: operation in r0, argument in r1, then BKPT 0xAB. */
#include "semihost.h"

#define SYS_WRITE0 0x04
#define SYS_EXIT   0x18
#define ADP_Stopped_ApplicationExit 0x20026
#define ADP_Stopped_RunTimeErrorUnknown 0x20023

static void sh_call(int op, const void *arg)
{
    register int r0 __asm__("r0") = op;
    register const void *r1 __asm__("r1") = arg;
    __asm__ volatile ("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
}

void sh_write0(const char *text)
{
    sh_call(SYS_WRITE0, text);
}

void sh_exit(int success)
{
    /* On 32-bit Arm the argument of SYS_EXIT is the reason code itself. */
    sh_call(SYS_EXIT, (const void *)(success ? ADP_Stopped_ApplicationExit
                                             : ADP_Stopped_RunTimeErrorUnknown));
    for (;;) {
    }
}
