// Runs before the C runtime: motors off first, then the reset cause saved and the watchdog off.
//
// .init3 comes after the stack is set up (.init2) and before .data/.bss are filled (.init4),
// so the saved flags live in .noinit. After a watchdog reset the watchdog stays enabled at its
// shortest period: it must be disabled here, or the chip resets again before setup() runs.
// Without a bootloader (ISP) MCUSR holds the cause. A bootloader clears it: optiboot 4.6 and
// later hand the value over in r2 (nothing before .init3 touches it), but the Uno's stock
// optiboot 4.4 does not, and r2 then holds whatever the last run left there. So r2 counts only
// when optiboot's version word (the last word of flash) says >= 4.6; otherwise the cause is
// unknown (0), not a guess.
#include <avr/io.h>
#include <avr/pgmspace.h>
#include <avr/wdt.h>

#include "board.h"
#include "fw_defaults.h"

uint8_t board_reset_flags __attribute__((section(".noinit")));

static const uint16_t OPTIBOOT_HANDS_OVER_R2 = 0x0406;  // optiboot 4.6

static_assert(RIG_PIN_ENA == 9 && RIG_PIN_ENB == 10, "ENA/ENB are PB1/PB2 below");
static_assert(RIG_PIN_IN1 == 7 && RIG_PIN_IN2 == 6 && RIG_PIN_IN3 == 5 && RIG_PIN_IN4 == 4,
              "IN1..IN4 are PD7..PD4 below");

extern "C" void early_init(void) __attribute__((naked, used, section(".init3")));

void early_init(void) {
  // ENA/ENB low before anything else (the bridge's enable lines), IN1..IN4 low: motors off.
  PORTB &= (uint8_t) ~(_BV(PB1) | _BV(PB2));
  DDRB |= _BV(PB1) | _BV(PB2);
  PORTD &= (uint8_t) ~(_BV(PD7) | _BV(PD6) | _BV(PD5) | _BV(PD4));
  DDRD |= _BV(PD7) | _BV(PD6) | _BV(PD5) | _BV(PD4);
  uint8_t handed_over;
  __asm__ __volatile__("mov %0, r2" : "=r"(handed_over));
  uint8_t mcusr = MCUSR;
  MCUSR = 0;
  wdt_disable();
  uint16_t optiboot_version = pgm_read_word(FLASHEND - 1);  // major << 8 | minor; 0xFFFF: erased
  bool hands_over = optiboot_version != 0xFFFF && optiboot_version >= OPTIBOOT_HANDS_OVER_R2;
  board_reset_flags = mcusr ? mcusr : hands_over ? handed_over : 0;
}
