// USART0 at 115200 8N1 with interrupt-driven receive and transmit rings.
//
// Own driver rather than HardwareSerial: its receive interrupt drops bytes silently when the
// ring is full, and the protocol counts them (COUNTERS rx_dropped); the transmit side needs a
// room query and a ring big enough that telemetry never makes a reply wait (fw_defaults.h).
// An E-stop byte is never lost to a full receive ring: it takes the newest byte's place.
#include <avr/interrupt.h>
#include <avr/io.h>
#include <util/atomic.h>

#include "board.h"
#include "fw_defaults.h"
#include "hal.h"
#include "protocol_gen.h"

static_assert((RIG_UART_RX_SIZE & (RIG_UART_RX_SIZE - 1)) == 0 && RIG_UART_RX_SIZE <= 256, "RX ring");
static_assert((RIG_UART_TX_SIZE & (RIG_UART_TX_SIZE - 1)) == 0 && RIG_UART_TX_SIZE <= 256, "TX ring");

namespace {
volatile uint8_t rx_ring[RIG_UART_RX_SIZE];
volatile uint8_t rx_head, rx_tail;
volatile uint32_t rx_dropped;
volatile char tx_ring[RIG_UART_TX_SIZE];
volatile uint8_t tx_head, tx_tail;
}  // namespace

ISR(USART_RX_vect) {
  uint8_t status = UCSR0A;
  uint8_t byte = UDR0;
  if (status & _BV(DOR0)) rx_dropped++;  // the hardware lost at least one byte before this one
  uint8_t next = (uint8_t)((rx_head + 1) & (RIG_UART_RX_SIZE - 1));
  if (next == rx_tail) {  // full: bytes are being lost anyway, and an E-stop must not be one
    rx_dropped++;
    if (byte == PROTO_ESTOP_BYTE) rx_ring[(uint8_t)(rx_head - 1) & (RIG_UART_RX_SIZE - 1)] = byte;
    return;
  }
  rx_ring[rx_head] = byte;
  rx_head = next;
}

ISR(USART_UDRE_vect) {
  if (tx_head == tx_tail) {
    UCSR0B &= (uint8_t)~_BV(UDRIE0);
    return;
  }
  UDR0 = tx_ring[tx_tail];
  tx_tail = (uint8_t)((tx_tail + 1) & (RIG_UART_TX_SIZE - 1));
}

void uart_init(uint32_t baud) {
  uint16_t ubrr =
      (uint16_t)((F_CPU + 4 * baud) / (8 * baud) - 1);  // double speed: 115200 is -> 117647 (+2.1 %)
  UBRR0 = ubrr;
  UCSR0A = _BV(U2X0);
  UCSR0C = _BV(UCSZ01) | _BV(UCSZ00);  // 8N1
  UCSR0B = _BV(RXEN0) | _BV(TXEN0) | _BV(RXCIE0);
}

int16_t uart_read(void) {
  if (rx_head == rx_tail) return -1;
  uint8_t byte = rx_ring[rx_tail];
  rx_tail = (uint8_t)((rx_tail + 1) & (RIG_UART_RX_SIZE - 1));
  return byte;
}

uint16_t hal_tx_room(void) {
  return (uint16_t)(RIG_UART_TX_SIZE - 1 - ((uint8_t)(tx_head - tx_tail) & (RIG_UART_TX_SIZE - 1)));
}

void hal_tx_write(const char *data, uint8_t n) {
  for (uint8_t i = 0; i < n; i++) {
    tx_ring[tx_head] = data[i];
    tx_head = (uint8_t)((tx_head + 1) & (RIG_UART_TX_SIZE - 1));
  }
  // Not atomic, and need not be: the interrupt clears UDRIE0 only on an empty ring, and the ring
  // holds the bytes just queued.
  UCSR0B |= _BV(UDRIE0);
}

uint32_t hal_rx_dropped(void) {
  uint32_t n;
  ATOMIC_BLOCK(ATOMIC_RESTORESTATE) {
    n = rx_dropped;
  }  // 32 bits: the ISR may write mid-read
  return n;
}
