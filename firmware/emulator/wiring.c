/* Wiring mistakes of the emulated rig (--wiring): properties of the hardware, not of the firmware. */
#include <stdio.h>
#include <string.h>

#include "rig.h"

typedef struct {
  const char *name;
  size_t offset; /* of the int flag in rig_wiring_t */
} wiring_fault_t;

#define FLAG(name, field) \
  { name, offsetof(rig_wiring_t, field) }

static const wiring_fault_t faults[] = {
    FLAG("enable_jumper_a", enable_jumper[0]),
    FLAG("enable_jumper_b", enable_jumper[1]),
    FLAG("reversed_a", reversed[0]),
    FLAG("reversed_b", reversed[1]),
    FLAG("dead_encoder_a", dead_encoder[0]),
    FLAG("dead_encoder_b", dead_encoder[1]),
    FLAG("noisy_encoder_a", noisy_encoder[0]),
    FLAG("noisy_encoder_b", noisy_encoder[1]),
    FLAG("encoders_swapped", encoders_swapped),
    FLAG("no_supply", no_supply),
    FLAG("valve_unheard", valve_unheard),
};

#define N_FAULTS (sizeof faults / sizeof faults[0])

static int *flag(rig_wiring_t *w, size_t i) {
  return (int *)((char *)w + faults[i].offset);
}

int wiring_parse(const char *list, rig_wiring_t *w, char *err, size_t errlen) {
  char copy[RIG_LINE_MAX];
  snprintf(copy, sizeof copy, "%s", list);
  for (char *tok = strtok(copy, ","); tok; tok = strtok(NULL, ",")) {
    size_t i = 0;
    while (i < N_FAULTS && strcmp(faults[i].name, tok)) i++;
    if (i == N_FAULTS) {
      int n = snprintf(err, errlen, "--wiring: unknown fault '%s'; valid:", tok);
      for (size_t k = 0; k < N_FAULTS && n > 0 && (size_t)n < errlen; k++)
        n += snprintf(err + n, errlen - (size_t)n, "%s %s", k ? "," : "", faults[k].name);
      return -1;
    }
    *flag(w, i) = 1;
  }
  return 0;
}

void wiring_status(rig_t *rig, json_t *j) {
  j_arr(j, "wiring");
  for (size_t i = 0; i < N_FAULTS; i++)
    if (*flag(&rig->opt.wiring, i)) j_str(j, NULL, faults[i].name);
  j_close(j);
}
