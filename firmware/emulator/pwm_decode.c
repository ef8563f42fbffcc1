/* Timer1 output decoding from TCCR1A/B, ICR1 and OCR1x (simavr 1.6 does not drive OC1A/OC1B in
 * most PWM modes, so the harness reads the registers the way the waveform generator would).
 *
 * WGM13:0 = (TCCR1B bits 4:3) << 2 | (TCCR1A bits 1:0), ATmega328P datasheet table 15-5:
 *   1/2/3   phase correct 8/9/10-bit, TOP 0xFF/0x1FF/0x3FF
 *   5/6/7   fast PWM 8/9/10-bit,      TOP 0xFF/0x1FF/0x3FF
 *   8/10    phase (and frequency) correct, TOP = ICR1
 *   9/11    phase (and frequency) correct, TOP = OCR1A
 *   14/15   fast PWM, TOP = ICR1 / OCR1A
 *   0/4/12  normal / CTC: no PWM
 * COM1x = 2 (non-inverting): duty = OCR1x / TOP, clamped to 1; COM1x = 3 (inverting): 1 - that.
 * Fast PWM really gives (OCR1x + 1) / (TOP + 1) with a one-count spike at OCR1x = 0; the
 * difference is below 1/TOP and a duty of exactly 0 must stop the motor, so OCR/TOP is used.
 * COM1A = 1 in modes 9, 11, 14, 15 toggles OC1A on compare: a 50 % square wave.
 * In the non-PWM modes a COM setting forces the pin after the first compare match
 * (toggle: 50 %, clear: 0, set: 1). COM = 0 or an unsupported combination leaves the pin to
 * PORTB, which is what analogWrite(pin, 0) and analogWrite(pin, 255) rely on (they clear COM
 * and write the port bit). A stopped timer (CS12:0 = 0) holds the compare latch at its reset
 * value 0. A pin whose DDRB bit is clear is not driven: the enable pull-down makes it 0.
 * OCR1x double buffering (new values take effect at TOP/BOTTOM, <= one PWM period) is ignored. */
#include "pwm_decode.h"

enum { TOP_NONE = 0, TOP_ICR1 = 1, TOP_OCR1A = 2 };

static const struct {
  uint8_t pwm;     /* 1 = a PWM mode */
  uint8_t top_src; /* TOP_ICR1 / TOP_OCR1A, or TOP_NONE with a fixed top */
  uint16_t top;
} wgm_table[16] = {
    [0] = {0, TOP_NONE, 0xFFFF}, [1] = {1, TOP_NONE, 0x00FF}, [2] = {1, TOP_NONE, 0x01FF},
    [3] = {1, TOP_NONE, 0x03FF}, [4] = {0, TOP_OCR1A, 0},     [5] = {1, TOP_NONE, 0x00FF},
    [6] = {1, TOP_NONE, 0x01FF}, [7] = {1, TOP_NONE, 0x03FF}, [8] = {1, TOP_ICR1, 0},
    [9] = {1, TOP_OCR1A, 0},     [10] = {1, TOP_ICR1, 0},     [11] = {1, TOP_OCR1A, 0},
    [12] = {0, TOP_ICR1, 0},     [13] = {0, TOP_NONE, 0},     [14] = {1, TOP_ICR1, 0},
    [15] = {1, TOP_OCR1A, 0},
};

const char *pwm_source_name(pwm_source_t source) {
  switch (source) {
    case PWM_SRC_PWM:
      return "pwm";
    case PWM_SRC_TOGGLE:
      return "toggle";
    case PWM_SRC_FORCED:
      return "compare";
    default:
      return "port";
  }
}

void pwm_decode_timer1(const timer1_regs_t *regs, int channel, int ddr, int port, pwm_channel_t *out) {
  int wgm = (regs->tccr1a & 0x03) | ((regs->tccr1b >> 3) & 0x03) << 2;
  int com = channel == 0 ? (regs->tccr1a >> 6) & 3 : (regs->tccr1a >> 4) & 3;
  int clock_running = (regs->tccr1b & 0x07) != 0;
  uint16_t top = wgm_table[wgm].top_src == TOP_ICR1    ? regs->icr1
                 : wgm_table[wgm].top_src == TOP_OCR1A ? regs->ocr1a
                                                       : wgm_table[wgm].top;

  out->wgm = wgm;
  out->com = com;
  out->top = wgm_table[wgm].pwm ? top : 0;
  out->ocr = channel == 0 ? regs->ocr1a : regs->ocr1b;
  out->source = PWM_SRC_PORT;
  out->duty = port ? 1.0 : 0.0;

  int toggle_capable = channel == 0 && (wgm == 9 || wgm == 11 || wgm == 14 || wgm == 15);
  if (wgm_table[wgm].pwm && com >= 2) {
    out->source = PWM_SRC_PWM;
    double d = top ? (out->ocr >= top ? 1.0 : (double)out->ocr / top) : 0.0;
    out->duty = !clock_running ? 0.0 : com == 3 ? 1.0 - d : d;
  } else if (wgm_table[wgm].pwm && com == 1 && toggle_capable) {
    out->source = PWM_SRC_TOGGLE;
    out->duty = clock_running ? 0.5 : 0.0;
  } else if (!wgm_table[wgm].pwm && com != 0) {
    out->source = PWM_SRC_FORCED;
    out->duty = !clock_running ? 0.0 : com == 1 ? 0.5 : com == 2 ? 0.0 : 1.0;
  }
  if (!ddr) out->duty = 0.0;
}
