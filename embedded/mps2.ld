/* MPS2 AN385 (Cortex-M3) and AN386 (Cortex-M4F), as QEMU and the boards map them:
 * ZBT SSRAM1 at 0x00000000 holds the image (the vector table must sit at 0),
 * ZBT SSRAM2/3 at 0x20000000 holds data and the stack. */
MEMORY
{
    ROM (rx)  : ORIGIN = 0x00000000, LENGTH = 4M
    RAM (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
}

ENTRY(Reset_Handler)
_estack = ORIGIN(RAM) + LENGTH(RAM);

SECTIONS
{
    .text :
    {
        LONG(_estack)              /* word 0 of the vector table: the initial stack pointer */
        KEEP(*(.vectors))          /* words 1..15: reset and fault handlers (startup.c) */
        *(.text .text.*)
        *(.rodata .rodata.*)
        . = ALIGN(4);
    } > ROM

    .ARM.exidx : { *(.ARM.exidx* .gnu.linkonce.armexidx.*) } > ROM

    .data : ALIGN(4)
    {
        _sdata = .;
        *(.data .data.*)
        . = ALIGN(4);
        _edata = .;
    } > RAM AT > ROM
    _sidata = LOADADDR(.data);

    .bss (NOLOAD) : ALIGN(4)
    {
        _sbss = .;
        *(.bss .bss.* COMMON)
        . = ALIGN(4);
        _ebss = .;
    } > RAM
}
