// What each request does: arguments checked against the spec's tables, the rig or the config
// told, reply fields filled. One handler per request, one table.
#ifndef COMMANDS_H
#define COMMANDS_H

#include <stdint.h>

#include "frame.h"

#define COMMAND_DEFERRED 0xFF  // the reply comes later, from command_poll (CFG_SAVE)

// Runs a parsed request: 0 = ACK with proto_req_nreply(req->msg) fields in reply, a PROTO_ERR_*
// code to NAK, or COMMAND_DEFERRED.
uint8_t command_run(const frame_request_t *req, uint32_t now_ms, int32_t *reply);
// Progress of a deferred request: COMMAND_DEFERRED while busy, then 0 (reply filled) or an error.
uint8_t command_poll(int32_t *reply);

void command_hello(int32_t *fields);  // PROTO_REC_HELLO_NFIELDS values (HELLO reply, BOOT event)

#endif
