// Board support for running the bare-metal example under QEMU's MPS2-AN500 model (a Cortex-M7,
// qemu-system-arm -M mps2-an500): the vector table the core reads at reset, placed at address 0
// by the link (-Wl,--section-start=.vectors=0). newlib's semihosting start-up (rdimon-crt0) then
// sets up the stack, .bss and the C library, and calls main; its exit ends QEMU. On a real board
// the vendor's start-up file takes this one's place.
#include <stdint.h>

extern "C" void _start(void);

namespace {
// The initial stack pointer: the top of the first 4 MB SRAM (the code and data sit below it).
constexpr uintptr_t kStackTop = 0x00400000u;
}  // namespace

// Reset: enable the FPU (full access to coprocessors 10 and 11 in CPACR: the code is built for
// the hard-float ABI, and the first floating-point instruction would fault otherwise), then the
// C start-up. Nothing here may use the FPU.
extern "C" void dffd_reset(void) {
    volatile uint32_t* const cpacr = reinterpret_cast<volatile uint32_t*>(0xE000ED88u);
    *cpacr = *cpacr | (0xFu << 20);
    __asm volatile("dsb\n\tisb" ::: "memory");
    _start();
}

extern "C" __attribute__((section(".vectors"), used)) void (*const dffd_vectors[2])(void) = {
    reinterpret_cast<void (*)(void)>(kStackTop), dffd_reset};
