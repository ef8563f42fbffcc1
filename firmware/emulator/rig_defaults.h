/* Every default and board constant of the emulated rig in one place (plant, encoders, timing, pins). */
#ifndef RIG_DEFAULTS_H
#define RIG_DEFAULTS_H

/* ---- the chip: an Arduino Uno (its ELF carries no .mmcu section) ---- */
#define RIG_MCU "atmega328p"
#define RIG_F_CPU 16000000u
#define RIG_BOOT_SECTION_MIN 0x7000u /* the largest boot section (BOOTSZ = 00: 2048 words) */
#define RIG_EEPROM_SIZE 1024u
#define RIG_EEPROM_MAGIC "spinrig eeprom1\n" /* 16 bytes before the image in --eeprom files */

/* ---- motor + L298N plant (see motor_plant.h for the maths) ----
 * No-load speed at full duty 25 Hz = 1500 rpm; motor B is 3 % weaker by default so the
 * controller has a real mismatch to correct. The firmware's default feed-forward
 * (offset 60 per mille, slope 37.6 per mille/Hz = (1 - 0.06) / 25) is exactly motor A. */
#define RIG_NO_LOAD_HZ_A 25.0
#define RIG_NO_LOAD_HZ_B (25.0 * 0.97)
#define RIG_TAU_S 0.25      /* driven: first-order time constant */
#define RIG_DEADBAND 0.06   /* static friction: drive fraction that just starts the shaft */
#define RIG_COAST_TAU_S 1.0 /* EN low: bridge open, only friction slows the shaft */
#define RIG_BRAKE_TAU_S 0.1 /* EN high, IN1 = IN2: motor shorted through the bridge */
#define RIG_BALL_K 0.0      /* ball coupling rate (1/s); 0 = no ball clamped */

/* ---- encoders: single-channel discs on INT0/INT1 ---- */
#define RIG_PPR 20 /* rising edges per revolution; 0 = none fitted */
#define RIG_PPR_MAX 10000
#define RIG_NOISE_RATE_HZ 25.0 /* noisy_encoder: mean rate of the spurious pulses (Poisson) */
#define RIG_NOISE_GLITCH_US 20 /* ... each one inverts the line this long */

/* ---- the valve: a solenoid driver on D8 (the README's pin for valve_pin 8) ---- */
#define RIG_VALVE_PIN 8
#define RIG_VALVE_MIN_PULSE_S 0.005 /* a shorter pulse does not move the solenoid */

/* ---- timing of the harness, in simulated time ---- */
#define RIG_PLANT_PERIOD_US 100       /* plant integration + encoder edge re-prediction */
#define RIG_IO_PERIOD_US 250          /* pty and control channel polling */
#define RIG_PACE_CHECK_RUNS 512       /* avr_run() calls between two wall-clock checks */
#define RIG_PACE_SLEEP_NS 300000LL    /* sleep only when more than this ahead of real time */
#define RIG_PACE_REBASE_NS 50000000LL /* this far behind: give up catching up, re-anchor */
#define RIG_RTF_WINDOW_NS 500000000LL

/* ---- buffers ---- */
#define RIG_RX_QUEUE 4096     /* host -> AVR bytes taken from the pty, waiting for the wire */
#define RIG_TX_INFLIGHT 64    /* AVR -> host bytes still being shifted out */
#define RIG_TX_BACKLOG 65536  /* AVR -> host bytes the pty could not take yet */
#define RIG_TRACE_BURST 128   /* bytes per uart trace event at most */
#define RIG_TRACE_GAP_BYTES 2 /* a pause this many byte times long ends a burst */
#define RIG_GPIO_HISTORY 16   /* last edges kept per probed pin */
#define RIG_LINE_MAX 1024     /* control channel line length */

/* ---- ATmega328P data-space addresses the harness watches ---- */
#define REG_PINB 0x23
#define REG_DDRB 0x24
#define REG_PORTB 0x25
#define REG_PINC 0x26
#define REG_DDRC 0x27
#define REG_PORTC 0x28
#define REG_PIND 0x29
#define REG_DDRD 0x2A
#define REG_PORTD 0x2B
#define REG_MCUSR 0x54
#define REG_TCCR1A 0x80
#define REG_TCCR1B 0x81
#define REG_ICR1L 0x86
#define REG_ICR1H 0x87
#define REG_OCR1AL 0x88
#define REG_OCR1AH 0x89
#define REG_OCR1BL 0x8A
#define REG_OCR1BH 0x8B
#define REG_UCSR0A 0xC0
#define REG_UCSR0B 0xC1
#define REG_UCSR0C 0xC2
#define REG_UBRR0L 0xC4
#define REG_UBRR0H 0xC5

/* ---- Uno wiring (spinrig): L298N and encoders ---- */
#define PIN_ENA_BIT 1   /* D9  = PB1 = OC1A */
#define PIN_ENB_BIT 2   /* D10 = PB2 = OC1B */
#define PIN_IN1_BIT 7   /* D7  = PD7 */
#define PIN_IN2_BIT 6   /* D6  = PD6 */
#define PIN_IN3_BIT 5   /* D5  = PD5 */
#define PIN_IN4_BIT 4   /* D4  = PD4 */
#define PIN_ENC_A_BIT 2 /* D2  = PD2 = INT0 */
#define PIN_ENC_B_BIT 3 /* D3  = PD3 = INT1 */

#endif
