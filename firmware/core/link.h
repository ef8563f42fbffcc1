// The core's serial link: frames in, replies out (cached, so a retransmit is answered without
// running the request again), events and telemetry out without blocking the loop.
#ifndef LINK_H
#define LINK_H

#include <stdint.h>

#include "frame.h"

void link_init(uint16_t tel_ms, uint32_t now_ms);
void link_rx_byte(uint8_t byte, uint32_t now_ms, uint32_t now_us);
void link_poll(uint32_t now_ms);

// An event; while a request runs, events wait until its reply is out.
void link_event(uint8_t evt, const int32_t *fields, uint8_t nfields);
void link_send_boot(void);

void link_set_tel_period(uint16_t ms);
const frame_rx_t *link_rx_counters(void);
uint32_t link_naks(void);

#endif
