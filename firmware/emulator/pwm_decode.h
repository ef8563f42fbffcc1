/* Timer1 output decoding: the duty an L298N enable input sees on OC1A (D9) or OC1B (D10). */
#ifndef PWM_DECODE_H
#define PWM_DECODE_H

#include <stdint.h>

typedef struct {
  uint8_t tccr1a, tccr1b;
  uint16_t icr1, ocr1a, ocr1b;
} timer1_regs_t;

typedef enum { PWM_SRC_PORT = 0, PWM_SRC_PWM, PWM_SRC_TOGGLE, PWM_SRC_FORCED } pwm_source_t;

typedef struct {
  double duty;         /* fraction of time the pin is high, 0..1 */
  int wgm;             /* waveform generation mode 0..15 */
  int com;             /* COM1x1:COM1x0 of this channel */
  uint16_t top;        /* counter TOP of the mode (0 if not a PWM mode) */
  uint16_t ocr;        /* OCR1x */
  pwm_source_t source; /* what decided the level: PORTB bit, PWM compare, ... */
} pwm_channel_t;

/* channel 0 = A (OC1A, PB1), 1 = B (OC1B, PB2). ddr/port: the pin's DDRB and PORTB bits. */
void pwm_decode_timer1(const timer1_regs_t *regs, int channel, int ddr, int port, pwm_channel_t *out);

const char *pwm_source_name(pwm_source_t source);

#endif
