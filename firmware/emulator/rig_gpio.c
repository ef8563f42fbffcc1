/* Valve/GPIO probe: level changes of the free pins (D8, D11-D13, A0-A5) with their sim time;
 * the valve's solenoid driver on D8 clicks at every high pulse long enough to move it.
 * A pin counts as high only while driven high (DDR and PORT bits set): an input, with or
 * without pull-up, cannot switch a valve driver. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "rig.h"

static const struct {
  int pin;
  char port;
  int bit;
} probed[RIG_GPIO_PINS] = {
    {8, 'B', 0},  {11, 'B', 3}, {12, 'B', 4}, {13, 'B', 5}, {14, 'C', 0},
    {15, 'C', 1}, {16, 'C', 2}, {17, 'C', 3}, {18, 'C', 4}, {19, 'C', 5},
};

static void record_edge(rig_t *rig, gpio_pin_t *g, int level, avr_cycle_count_t now) {
  g->level = level;
  g->last_change = now;
  if (level) {
    g->rises++;
    g->high_since = now;
  } else if (g->rises > g->pulses) {
    g->pulses++;
    g->last_high_s = rig_seconds(rig, now - g->high_since);
    if (g->pin == RIG_VALVE_PIN && !rig->opt.wiring.valve_unheard && g->last_high_s >= RIG_VALVE_MIN_PULSE_S)
      rig->valve_clicks++;
  }
  g->hist[g->hist_next].cycle = now;
  g->hist[g->hist_next].level = (uint8_t)level;
  g->hist_next = (g->hist_next + 1) % RIG_GPIO_HISTORY;
  if (g->hist_len < RIG_GPIO_HISTORY) g->hist_len++;
  if (!rig->trace) return;
  char buf[160];
  json_t j;
  rig_event_begin(rig, &j, buf, sizeof buf, "gpio", now);
  j_int(&j, "pin", g->pin);
  j_int(&j, "level", level);
  if (!level && g->pulses) j_num(&j, "high_s", g->last_high_s);
  rig_emit(rig, j_finish(&j));
}

void gpio_refresh(rig_t *rig) {
  avr_t *avr = rig->avr;
  for (int i = 0; i < RIG_GPIO_PINS; i++) {
    gpio_pin_t *g = &rig->gpio[i];
    int ddr = g->port == 'B' ? REG_DDRB : REG_DDRC;
    int port = g->port == 'B' ? REG_PORTB : REG_PORTC;
    int out = (avr->data[ddr] >> g->bit) & 1;
    int set = (avr->data[port] >> g->bit) & 1;
    g->mode = out ? 2 : set ? 1 : 0;
    int level = out && set;
    if (level != g->level) record_edge(rig, g, level, avr->cycle);
  }
}

static void on_port(struct avr_irq_t *irq, uint32_t value, void *param) {
  (void)irq;
  (void)value;
  gpio_refresh(param);
}

void gpio_init(rig_t *rig) {
  memset(rig->gpio, 0, sizeof rig->gpio);
  for (int i = 0; i < RIG_GPIO_PINS; i++) {
    rig->gpio[i].pin = probed[i].pin;
    rig->gpio[i].port = probed[i].port;
    rig->gpio[i].bit = probed[i].bit;
  }
  avr_irq_register_notify(avr_iomem_getirq(rig->avr, REG_PORTB, NULL, AVR_IOMEM_IRQ_ALL), on_port, rig);
  avr_irq_register_notify(avr_iomem_getirq(rig->avr, REG_PORTC, NULL, AVR_IOMEM_IRQ_ALL), on_port, rig);
}

void gpio_status(rig_t *rig, json_t *j) {
  static const char *modes[] = {"in", "pullup", "out"};
  j_obj(j, "gpio");
  for (int i = 0; i < RIG_GPIO_PINS; i++) {
    gpio_pin_t *g = &rig->gpio[i];
    char key[8];
    snprintf(key, sizeof key, "%d", g->pin);
    j_obj(j, key);
    j_int(j, "level", g->level);
    j_str(j, "mode", modes[g->mode]);
    j_int(j, "pulses", (long long)g->pulses);
    j_int(j, "rises", (long long)g->rises);
    j_num(j, "last_high_s", g->pulses ? g->last_high_s : NAN);
    j_num(j, "high_for_s", g->level ? rig_seconds(rig, rig->avr->cycle - g->high_since) : 0.0);
    j_num(j, "last_change_t", g->hist_len ? rig_seconds(rig, g->last_change) : NAN);
    j_arr(j, "edges");
    for (int k = 0; k < g->hist_len; k++) {
      int idx = (g->hist_next - g->hist_len + k + RIG_GPIO_HISTORY) % RIG_GPIO_HISTORY;
      j_arr(j, NULL);
      j_num(j, NULL, rig_seconds(rig, g->hist[idx].cycle));
      j_int(j, NULL, g->hist[idx].level);
      j_close(j);
    }
    j_close(j);
    j_close(j);
  }
  j_close(j);
  j_obj(j, "valve");
  j_int(j, "pin", RIG_VALVE_PIN);
  j_bool(j, "listening", !rig->opt.wiring.valve_unheard);
  j_int(j, "clicks", (long long)rig->valve_clicks);
  j_close(j);
}
