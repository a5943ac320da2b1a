/* Arm semihosting: the debugger (here QEMU, -semihosting-config enable=on) prints for us. */
#ifndef SEMIHOST_H
#define SEMIHOST_H

void sh_write0(const char *text);               /* SYS_WRITE0: a NUL-terminated string */
void sh_exit(int success) __attribute__((noreturn));  /* SYS_EXIT: QEMU exits 0 or 1 */

#endif
