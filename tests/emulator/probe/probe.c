/* Harness probe: a tiny ATmega328P program that lets the emulator's tests drive every pin and
 * register the rig model watches, over UART0 at 115200 baud (one reply line per command).
 *
 *   x TEXT         echo TEXT                      w AA VV     write data-space register AA
 *   W AA VVVV      16-bit write (high, then low)  r AA        read register: "r AA=VV"
 *   m              MCUSR at boot: "mcusr=XX"      c           INT0/INT1 rising edges: "c A B"
 *   p Pn US        drive pin n of port P high for US microseconds (interrupts off): "ok"
 *   E AAA VV       EEPROM write                   R AAA       EEPROM read: "R AAA=VV"
 *   n              bytes received since boot      z 0|1       idle in SLEEP_MODE_IDLE or busy
 *   d              enable the watchdog (15 ms) and hang
 *   k              crash the simulated core (a store beyond the end of RAM)
 * Unknown lines are answered "? LINE". Values are hexadecimal. While busy-idling the probe keeps
 * rewriting PORTD (pull-ups on PD2/PD3 included), which must not disturb the encoder inputs. */
#include <avr/eeprom.h>
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/sleep.h>
#include <avr/wdt.h>
#include <stdint.h>
#include <util/delay_basic.h>

uint8_t boot_mcusr __attribute__((section(".noinit")));

void save_reset_cause(void) __attribute__((naked, used, section(".init3")));
void save_reset_cause(void) {
  boot_mcusr = MCUSR;
  MCUSR = 0;
  wdt_disable();
}

static volatile uint8_t rx_buf[128];
static volatile uint8_t rx_head, rx_tail;
static volatile uint32_t rx_count;
static volatile uint32_t edges_a, edges_b;

ISR(USART_RX_vect) {
  uint8_t c = UDR0;
  uint8_t next = (uint8_t)((rx_head + 1) & 127);
  rx_count++;
  if (next != rx_tail) {
    rx_buf[rx_head] = c;
    rx_head = next;
  }
}

ISR(INT0_vect) {
  edges_a++;
}
ISR(INT1_vect) {
  edges_b++;
}

static void put(char c) {
  while (!(UCSR0A & _BV(UDRE0)))
    ;
  UDR0 = (uint8_t)c;
}

static void puts_(const char *s) {
  while (*s) put(*s++);
}

static void put_hex(uint32_t v, uint8_t digits) {
  while (digits--) put("0123456789abcdef"[(v >> (4 * digits)) & 15]);
}

static const char *parse_hex(const char *s, uint32_t *v) {
  *v = 0;
  while (*s == ' ') s++;
  for (;; s++) {
    char c = *s;
    uint8_t d;
    if (c >= '0' && c <= '9')
      d = (uint8_t)(c - '0');
    else if (c >= 'a' && c <= 'f')
      d = (uint8_t)(c - 'a' + 10);
    else
      return s;
    *v = *v << 4 | d;
  }
}

static volatile uint8_t *port_reg(char p, uint8_t offset) {
  uint8_t base = p == 'B' ? 0x23 : p == 'C' ? 0x26 : 0x29; /* PINx; DDRx = +1, PORTx = +2 */
  return (volatile uint8_t *)(uint16_t)(base + offset);
}

/* exactly 16 * us cycles high (plus the constant cost of the two port writes) */
static void pulse(char p, uint8_t bit, uint32_t us) {
  volatile uint8_t *ddr = port_reg(p, 1), *port = port_reg(p, 2);
  *ddr |= (uint8_t)(1u << bit);
  cli();
  *port |= (uint8_t)(1u << bit);
  while (us > 16000) {
    _delay_loop_2(64000); /* 4 cycles per count: 16 ms */
    us -= 16000;
  }
  if (us) _delay_loop_2((uint16_t)(us * 4));
  *port &= (uint8_t) ~(1u << bit);
  sei();
}

static void reply_ok(void) {
  puts_("ok\n");
}

static void run(char *line) {
  uint32_t a, v;
  const char *s = line + 1;
  switch (line[0]) {
    case 'x':
      puts_(line[1] == ' ' ? line + 2 : line + 1);
      put('\n');
      return;
    case 'w':
      s = parse_hex(s, &a);
      parse_hex(s, &v);
      *(volatile uint8_t *)(uint16_t)a = (uint8_t)v;
      reply_ok();
      return;
    case 'W':
      s = parse_hex(s, &a);
      parse_hex(s, &v);
      *(volatile uint8_t *)(uint16_t)(a + 1) = (uint8_t)(v >> 8);
      *(volatile uint8_t *)(uint16_t)a = (uint8_t)v;
      reply_ok();
      return;
    case 'r':
      parse_hex(s, &a);
      puts_("r ");
      put_hex(a, 2);
      put('=');
      put_hex(*(volatile uint8_t *)(uint16_t)a, 2);
      put('\n');
      return;
    case 'm':
      puts_("mcusr=");
      put_hex(boot_mcusr, 2);
      put('\n');
      return;
    case 'c': {
      cli();
      uint32_t ea = edges_a, eb = edges_b;
      sei();
      puts_("c ");
      put_hex(ea, 8);
      put(' ');
      put_hex(eb, 8);
      put('\n');
      return;
    }
    case 'n': {
      cli();
      uint32_t n = rx_count;
      sei();
      puts_("n ");
      put_hex(n, 8);
      put('\n');
      return;
    }
    case 'p':
      if (line[1] == ' ' && (line[2] == 'B' || line[2] == 'C' || line[2] == 'D')) {
        char p = line[2];
        s = parse_hex(line + 3, &a);
        parse_hex(s, &v);
        pulse(p, (uint8_t)a, v);
        reply_ok();
        return;
      }
      break;
    case 'E':
      s = parse_hex(s, &a);
      parse_hex(s, &v);
      eeprom_write_byte((uint8_t *)(uint16_t)a, (uint8_t)v);
      reply_ok();
      return;
    case 'R':
      parse_hex(s, &a);
      puts_("R ");
      put_hex(a, 3);
      put('=');
      put_hex(eeprom_read_byte((const uint8_t *)(uint16_t)a), 2);
      put('\n');
      return;
    case 'z':
      parse_hex(s, &v);
      set_sleep_mode(SLEEP_MODE_IDLE);
      if (v)
        sleep_enable();
      else
        sleep_disable();
      reply_ok();
      return;
    case 'k':
      puts_("crash\n");
      *(volatile uint8_t *)0x0900 = 1;
      break;
    case 'd':
      puts_("watchdog\n");
      wdt_enable(WDTO_15MS);
      for (;;)
        ;
  }
  puts_("? ");
  puts_(line);
  put('\n');
}

int main(void) {
  UCSR0A = _BV(U2X0);
  UBRR0H = 0;
  UBRR0L = 16; /* 115200 baud with U2X0, as the Arduino core sets it */
  UCSR0C = _BV(UCSZ01) | _BV(UCSZ00);
  UCSR0B = _BV(RXEN0) | _BV(TXEN0) | _BV(RXCIE0);
  PORTD |= _BV(PD2) | _BV(PD3);                              /* INPUT_PULLUP on the encoder pins */
  EICRA = _BV(ISC01) | _BV(ISC00) | _BV(ISC11) | _BV(ISC10); /* rising edges */
  EIFR = _BV(INTF0) | _BV(INTF1);
  EIMSK = _BV(INT0) | _BV(INT1);
  sei();
  puts_("probe boot mcusr=");
  put_hex(boot_mcusr, 2);
  put('\n');

  static char line[160];
  uint8_t len = 0;
  for (;;) {
    cli();
    int have = rx_tail != rx_head;
    if (!have && (SMCR & _BV(SE))) {
      sei();
      sleep_cpu(); /* the next interrupt (UART, INT0/1) wakes us */
      continue;
    }
    sei();
    if (!have) {
      PORTD = PORTD; /* rewrite the pull-ups: must not disturb the encoder levels */
      continue;
    }
    char c = (char)rx_buf[rx_tail];
    rx_tail = (uint8_t)((rx_tail + 1) & 127);
    if (c == '\n') {
      line[len] = 0;
      if (len) run(line);
      len = 0;
    } else if (c != '\r' && len < sizeof line - 1) {
      line[len++] = c;
    }
  }
}
