/* UART0 <-> pty bridge: the host opens the pty slave like a USB serial port.
 *
 * The harness keeps its own slave descriptor open in raw mode (so a client may close and
 * reopen the port without the master seeing a hang-up) and never reads it; the master is
 * non-blocking and is serviced from the simulation thread only.
 *
 * Host -> AVR: bytes read from the master wait in a queue and go on the "wire" one byte time
 * apart (timing: see feeder()); a byte is handed to UART_IRQ_INPUT only once the firmware has
 * read the previous one (the XON notification wakes the feeder), so none is ever overrun.
 * A byte that is complete on the wire before the firmware has read the one before it counts in
 * rx_late: the chip would hold it in its second receive buffer; a third would overrun (DOR).
 * With the receiver disabled (RXEN0 = 0, e.g. right after a reset) a byte is lost on the
 * wire, as on hardware, and counted in rx_dropped. Injected line noise shares the wire with
 * the host's bytes, interleaved byte by byte.
 *
 * AVR -> host: a byte written to UDR0 reaches the pty when its stop bit has been shifted out
 * (one byte time after the write). What the pty cannot take waits in a backlog; what does not
 * fit there, or arrives while the port is unplugged, is counted in tx_dropped.
 *
 * Auto-reset for avrdude (only with --bootloader): a pty has no DTR line, so the pulse avrdude
 * gives it before it talks to the bootloader cannot reach the harness. Instead, STK500's
 * GET_SYNC ("0 ", 0x30 0x20) arriving at the start of a line while the application runs is
 * taken as that pulse: those two bytes are dropped (they would have reached the chip while it
 * was in reset) and the AVR gets an external reset; the bootloader answers avrdude's next try.
 * Protocol frames start with '$', so they never look like GET_SYNC.
 *
 * Byte time: simavr 1.6 counts a parity bit in every frame (11 bits for 8N1); the harness
 * recomputes it from UBRR0, U2X0, UCSZ0, UPM0 and USBS0 after the firmware sets the baud rate:
 * 8N1 at UBRR0 = 16 with U2X0 is 17 * 8 * 10 = 1360 cycles = 85 us. */
#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <termios.h>
#include <unistd.h>

#include "rig.h"

static avr_cycle_count_t feeder(avr_t *avr, avr_cycle_count_t when, void *param);
static avr_cycle_count_t tx_release(avr_t *avr, avr_cycle_count_t when, void *param);

static avr_uart_t *find_uart0(avr_t *avr) {
  for (avr_io_t *io = avr->io_port; io; io = io->next)
    if (io->kind && !strcmp(io->kind, "uart") && ((avr_uart_t *)io)->name == '0') return (avr_uart_t *)io;
  return NULL;
}

static avr_cycle_count_t byte_cycles(const rig_t *rig) {
  return rig->uart.uart->cycles_per_byte ? rig->uart.uart->cycles_per_byte : 1;
}

static void fix_byte_time(rig_t *rig) {
  if (!rig->uart.baud_set) return;
  const uint8_t *d = rig->avr->data;
  static const int data_bits[8] = {5, 6, 7, 8, 8, 8, 8, 9};
  unsigned ubrr = d[REG_UBRR0L] | (d[REG_UBRR0H] & 0x0F) << 8;
  unsigned bit_cycles = (ubrr + 1) * ((d[REG_UCSR0A] & 0x02) ? 8 : 16);
  int ucsz = ((d[REG_UCSR0C] >> 1) & 3) | (d[REG_UCSR0B] & 0x04);
  int bits = 1 + data_bits[ucsz] + (((d[REG_UCSR0C] >> 4) & 3) ? 1 : 0) + ((d[REG_UCSR0C] & 0x08) ? 2 : 1);
  rig->uart.uart->cycles_per_byte = (avr_cycle_count_t)bit_cycles * bits;
}

static void on_baud_register(struct avr_irq_t *irq, uint32_t value, void *param) {
  (void)irq;
  (void)value;
  fix_byte_time(param);
}

static void on_ubrr_low(struct avr_irq_t *irq, uint32_t value, void *param) {
  ((rig_t *)param)->uart.baud_set = 1;
  on_baud_register(irq, value, param);
}

/* ---- trace bursts ---- */

static void burst_flush(rig_t *rig, uart_burst_t *b, const char *ev) {
  if (!b->n) return;
  char buf[160 + 2 * RIG_TRACE_BURST];
  json_t j;
  rig_event_begin(rig, &j, buf, sizeof buf, ev, b->first);
  j_num(&j, "t_end", rig_seconds(rig, b->last));
  j_int(&j, "n", (long long)b->n);
  j_hex(&j, "hex", b->data, b->n);
  rig_emit(rig, j_finish(&j));
  b->n = 0;
}

static void burst_add(rig_t *rig, uart_burst_t *b, const char *ev, uint8_t byte, avr_cycle_count_t t) {
  avr_cycle_count_t gap = RIG_TRACE_GAP_BYTES * byte_cycles(rig);
  if (b->n && (t - b->last > gap || b->n == RIG_TRACE_BURST)) burst_flush(rig, b, ev);
  if (!rig->trace) return;
  if (!b->n) b->first = t;
  b->data[b->n++] = byte;
  b->last = t;
}

static void bursts_check(rig_t *rig, int force) {
  avr_cycle_count_t gap = RIG_TRACE_GAP_BYTES * byte_cycles(rig);
  avr_cycle_count_t now = rig->avr->cycle;
  uart_bridge_t *u = &rig->uart;
  if (u->rx_burst.n && (force || now > u->rx_burst.last + gap)) burst_flush(rig, &u->rx_burst, "rx");
  if (u->tx_burst.n && (force || now > u->tx_burst.last + gap)) burst_flush(rig, &u->tx_burst, "tx");
}

/* ---- pty ---- */

static int pty_open(rig_t *rig) {
  uart_bridge_t *u = &rig->uart;
  int m = posix_openpt(O_RDWR | O_NOCTTY | O_CLOEXEC);
  if (m < 0 || grantpt(m) < 0 || unlockpt(m) < 0) {
    fprintf(stderr, "rig-emulator: cannot create a pty: %s\n", strerror(errno));
    if (m >= 0) close(m);
    return -1;
  }
  const char *name = ptsname(m);
  int s = name ? open(name, O_RDWR | O_NOCTTY | O_CLOEXEC) : -1;
  if (s < 0) {
    fprintf(stderr, "rig-emulator: cannot open the pty slave: %s\n", strerror(errno));
    close(m);
    return -1;
  }
  struct termios t;
  if (tcgetattr(s, &t) == 0) {
    cfmakeraw(&t);
    cfsetispeed(&t, B115200);
    cfsetospeed(&t, B115200);
    tcsetattr(s, TCSANOW, &t);
  }
  fcntl(m, F_SETFL, fcntl(m, F_GETFL) | O_NONBLOCK);
  snprintf(u->path, sizeof u->path, "%s", name);
  u->master = m;
  u->slave = s;
  u->pty_opens++;
  return 0;
}

static void backlog_flush(rig_t *rig) {
  uart_bridge_t *u = &rig->uart;
  while (u->backlog_len && u->master >= 0) {
    size_t chunk = u->backlog_len;
    if (u->backlog_head + chunk > RIG_TX_BACKLOG) chunk = RIG_TX_BACKLOG - u->backlog_head;
    ssize_t n = write(u->master, u->backlog + u->backlog_head, chunk);
    if (n <= 0) break;
    u->backlog_head = (u->backlog_head + (size_t)n) % RIG_TX_BACKLOG;
    u->backlog_len -= (size_t)n;
  }
}

static void tx_deliver(rig_t *rig, uint8_t byte, avr_cycle_count_t t) {
  uart_bridge_t *u = &rig->uart;
  u->tx_bytes++;
  burst_add(rig, &u->tx_burst, "tx", byte, t);
  if (u->master < 0 || u->backlog_len == RIG_TX_BACKLOG) {
    u->tx_dropped++;
    return;
  }
  u->backlog[(u->backlog_head + u->backlog_len) % RIG_TX_BACKLOG] = byte;
  u->backlog_len++;
}

/* ---- AVR -> host ---- */

/* the oldest byte in flight reaches the host at cycle t */
static void inflight_deliver_oldest(rig_t *rig, avr_cycle_count_t t) {
  uart_bridge_t *u = &rig->uart;
  tx_deliver(rig, u->inflight[u->inflight_head].byte, t);
  u->inflight_head = (u->inflight_head + 1) % RIG_TX_INFLIGHT;
  u->inflight_len--;
}

static void on_uart_output(struct avr_irq_t *irq, uint32_t value, void *param) {
  rig_t *rig = param;
  uart_bridge_t *u = &rig->uart;
  (void)irq;
  avr_cycle_count_t release = rig->avr->cycle + byte_cycles(rig);
  if (u->inflight_len == RIG_TX_INFLIGHT) /* no room: the oldest goes early, the order stays */
    inflight_deliver_oldest(rig, rig->avr->cycle);
  size_t slot = (u->inflight_head + u->inflight_len) % RIG_TX_INFLIGHT;
  u->inflight[slot].byte = (uint8_t)value;
  u->inflight[slot].release = release;
  u->inflight_len++;
  if (avr_cycle_timer_status(rig->avr, tx_release, rig) == 0)
    avr_cycle_timer_register(rig->avr, release - rig->avr->cycle, tx_release, rig);
}

static avr_cycle_count_t tx_release(avr_t *avr, avr_cycle_count_t when, void *param) {
  rig_t *rig = param;
  uart_bridge_t *u = &rig->uart;
  (void)avr;
  while (u->inflight_len && u->inflight[u->inflight_head].release <= when)
    inflight_deliver_oldest(rig, u->inflight[u->inflight_head].release);
  backlog_flush(rig);
  return u->inflight_len ? u->inflight[u->inflight_head].release : 0;
}

/* ---- host -> AVR ---- */

static int rx_enabled(const rig_t *rig) {
  return (rig->avr->data[REG_UCSR0B] >> 4) & 1; /* RXEN0 */
}

static int rx_fifo_empty(const rig_t *rig) {
  return rig->uart.uart->input.read == rig->uart.uart->input.write;
}

static int next_wire_byte(rig_t *rig, uint8_t *byte, int *noise) {
  uart_bridge_t *u = &rig->uart;
  int host = u->rx_len > 0;
  if (u->noise_pending && (!host || (rig_random(rig) & 1))) {
    do *byte = (uint8_t)rig_random(rig);
    while (u->noise_excluded[*byte]);
    u->noise_pending--;
    *noise = 1;
    return 1;
  }
  if (!host) return 0;
  *byte = u->rxq[u->rx_head];
  u->rx_head = (u->rx_head + 1) % RIG_RX_QUEUE;
  u->rx_len--;
  *noise = 0;
  return 1;
}

/* Byte timing. Each byte has a wire slot s (its start bit): the previous byte's slot plus one
 * byte time C, or the moment it reached the harness if the line was idle. It is readable at
 * s + C, the end of its stop bit. simavr makes a byte handed to an empty receive FIFO readable
 * one "cycles_per_byte" later, so the byte goes in when the FIFO is empty, with that delay
 * set for it to s + C - now (at least 1). A firmware slower than the wire gets each byte
 * as soon as it has read the one before, as from the chip's second receive buffer, and the
 * wire waits instead of overrunning. */
static avr_cycle_count_t feeder(avr_t *avr, avr_cycle_count_t when, void *param) {
  rig_t *rig = param;
  uart_bridge_t *u = &rig->uart;
  (void)avr;
  if (!u->rx_len && !u->noise_pending) return 0;
  if (when < u->next_slot) return u->next_slot;
  avr_cycle_count_t c = byte_cycles(rig);
  if (!rx_fifo_empty(rig)) {
    u->feeder_blocked = 1; /* the XON notification brings us back sooner */
    return when + c;
  }
  u->feeder_blocked = 0;
  uint8_t byte = 0;
  int noise = 0;
  next_wire_byte(rig, &byte, &noise);
  avr_cycle_count_t readable = u->next_slot + c > when ? u->next_slot + c : when + 1;
  if (u->next_slot + c < when)
    u->rx_late++; /* complete on the wire before the firmware read the one before it */
  if (!rx_enabled(rig)) {
    u->rx_dropped++;
  } else {
    u->uart->cycles_per_byte = readable - when;
    avr_raise_irq(u->in_irq, byte);
    u->uart->cycles_per_byte = c;
    u->rx_bytes++;
    u->rx_noise += (uint64_t)noise;
    burst_add(rig, &u->rx_burst, "rx", byte, readable);
  }
  u->next_slot += c;
  return (u->rx_len || u->noise_pending) ? (u->next_slot > when ? u->next_slot : when + 1) : 0;
}

/* bytes reaching an idle line start their slots now */
static void line_wakes(rig_t *rig) {
  uart_bridge_t *u = &rig->uart;
  if (!u->rx_len && !u->noise_pending && u->next_slot < rig->avr->cycle) u->next_slot = rig->avr->cycle;
}

static void feeder_kick(rig_t *rig) {
  uart_bridge_t *u = &rig->uart;
  if (avr_cycle_timer_status(rig->avr, feeder, rig) != 0) return;
  avr_cycle_count_t now = rig->avr->cycle;
  avr_cycle_timer_register(rig->avr, u->next_slot > now ? u->next_slot - now : 1, feeder, rig);
}

static void on_uart_xon(struct avr_irq_t *irq, uint32_t value, void *param) {
  rig_t *rig = param;
  (void)irq;
  if (value && rig->uart.feeder_blocked) {
    rig->uart.feeder_blocked = 0;
    avr_cycle_timer_register(rig->avr, 1, feeder, rig);
  }
}

static int app_running(const rig_t *rig) {
  return rig->avr->pc < rig->avr->reset_pc;
}

/* The byte `back` places before the end of the host queue (0 = the newest). */
static uint8_t queued(const uart_bridge_t *u, size_t back) {
  return u->rxq[(u->rx_head + u->rx_len - 1 - back) % RIG_RX_QUEUE];
}

/* GET_SYNC at a line start (after '\n' or an idle line): the DTR pulse avrdude would have sent. */
static void stk500_autoreset(rig_t *rig) {
  uart_bridge_t *u = &rig->uart;
  if (!rig->opt.bootloader || rig->reset_request || !app_running(rig) || u->rx_len < 2) return;
  if (queued(u, 1) != 0x30 || queued(u, 0) != 0x20) return;
  if (u->rx_len > 2 && queued(u, 2) != '\n') return;
  u->rx_len -= 2;
  u->rx_dropped += 2;
  u->autoresets++;
  rig->reset_request = 1;
  rig->reset_flush = 0;
  rig->reset_quiet = 1; /* nobody on the control channel asked: no reply */
  rig->main_pending = 1;
}

void uart_bridge_poll(rig_t *rig) {
  uart_bridge_t *u = &rig->uart;
  int got = 0;
  line_wakes(rig);
  while (u->master >= 0 && u->rx_len < RIG_RX_QUEUE) {
    size_t tail = (u->rx_head + u->rx_len) % RIG_RX_QUEUE;
    size_t room = RIG_RX_QUEUE - u->rx_len;
    if (tail + room > RIG_RX_QUEUE) room = RIG_RX_QUEUE - tail;
    ssize_t n = read(u->master, u->rxq + tail, room);
    if (n <= 0) break;
    u->rx_len += (size_t)n;
    got = 1;
    stk500_autoreset(rig);
  }
  if (got) feeder_kick(rig);
  backlog_flush(rig);
  bursts_check(rig, 0);
}

void uart_bridge_wait_fds(rig_t *rig, long long timeout_ns, int watch_stdin) {
  uart_bridge_t *u = &rig->uart;
  struct pollfd fds[2];
  int n = 0;
  if (watch_stdin) fds[n++] = (struct pollfd){.fd = 0, .events = POLLIN};
  if (u->master >= 0 && u->rx_len < RIG_RX_QUEUE)
    fds[n++] = (struct pollfd){.fd = u->master, .events = POLLIN};
  struct timespec ts = {.tv_sec = timeout_ns / 1000000000LL, .tv_nsec = timeout_ns % 1000000000LL};
  ppoll(fds, (nfds_t)n, &ts, NULL);
}

/* ---- faults, resets ---- */

void uart_bridge_inject_noise(rig_t *rig, uint64_t count, const uint8_t excluded[256]) {
  line_wakes(rig);
  memcpy(rig->uart.noise_excluded, excluded, 256);
  rig->uart.noise_pending += count;
  feeder_kick(rig);
}

void uart_bridge_clear_noise(rig_t *rig) {
  rig->uart.noise_pending = 0;
}

int uart_bridge_unplug(rig_t *rig) {
  uart_bridge_t *u = &rig->uart;
  if (u->master < 0) return -1;
  close(u->master);
  close(u->slave);
  u->master = u->slave = -1;
  u->path[0] = 0;
  u->rx_dropped += u->rx_len; /* host bytes still in the cable are gone */
  u->rx_len = 0;
  u->tx_dropped += u->backlog_len;
  u->backlog_len = 0;
  return 0;
}

int uart_bridge_replug(rig_t *rig) {
  if (rig->uart.master >= 0) return 0;
  return pty_open(rig);
}

void uart_bridge_after_reset(rig_t *rig, int flush_output) {
  uart_bridge_t *u = &rig->uart;
  u->baud_set = 0;
  u->tx_dropped += u->inflight_len; /* a byte being shifted out is cut by the reset */
  u->inflight_len = 0;
  if (flush_output) {
    u->tx_dropped += u->backlog_len;
    u->backlog_len = 0;
    if (u->slave >= 0) tcflush(u->slave, TCIFLUSH);
  }
  bursts_check(rig, 1);
  u->feeder_blocked = 0;
  u->next_slot = rig->avr->cycle;
  if (u->rx_len || u->noise_pending) feeder_kick(rig);
}

int uart_bridge_init(rig_t *rig) {
  uart_bridge_t *u = &rig->uart;
  avr_t *avr = rig->avr;
  memset(u, 0, sizeof *u);
  u->master = u->slave = -1;
  u->uart = find_uart0(avr);
  if (!u->uart) {
    fprintf(stderr, "rig-emulator: the simulated %s has no UART0\n", RIG_MCU);
    return -1;
  }
  uint32_t flags = 0; /* no stdio echo, no poll-sleep: the harness paces the simulation */
  avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);
  u->in_irq = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT);
  avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT), on_uart_output,
                          rig);
  avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XON), on_uart_xon, rig);
  avr_irq_register_notify(avr_iomem_getirq(avr, REG_UBRR0L, NULL, AVR_IOMEM_IRQ_ALL), on_ubrr_low, rig);
  static const int timing_regs[] = {REG_UBRR0H, REG_UCSR0A, REG_UCSR0C};
  for (size_t i = 0; i < sizeof timing_regs / sizeof timing_regs[0]; i++)
    avr_irq_register_notify(avr_iomem_getirq(avr, timing_regs[i], NULL, AVR_IOMEM_IRQ_ALL), on_baud_register,
                            rig);
  return pty_open(rig);
}

void uart_bridge_close(rig_t *rig) {
  uart_bridge_unplug(rig);
}

void uart_bridge_status(rig_t *rig, json_t *j) {
  uart_bridge_t *u = &rig->uart;
  j_obj(j, "uart");
  j_int(j, "rx", (long long)u->rx_bytes);
  j_int(j, "rx_noise", (long long)u->rx_noise);
  j_int(j, "rx_dropped", (long long)u->rx_dropped);
  j_int(j, "autoresets", (long long)u->autoresets);
  j_int(j, "rx_late", (long long)u->rx_late);
  j_int(j, "rx_pending", (long long)u->rx_len);
  j_int(j, "noise_pending", (long long)u->noise_pending);
  j_int(j, "tx", (long long)u->tx_bytes);
  j_int(j, "tx_dropped", (long long)u->tx_dropped);
  j_int(j, "tx_backlog", (long long)u->backlog_len);
  j_num(j, "byte_us", 1e6 * rig_seconds(rig, byte_cycles(rig)));
  j_bool(j, "rx_enabled", rx_enabled(rig));
  j_int(j, "pty_opens", (long long)u->pty_opens);
  j_close(j);
}
