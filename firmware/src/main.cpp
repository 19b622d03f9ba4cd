// HuePick firmware entry: only the board glue. The UART, the TWI, the EEPROM and a
// microsecond clock are wired to the portable controller (firmware/lib/controller), which
// does everything else. Each has its own few lines here instead of Arduino's Serial, Wire
// and wiring timer: the firmware needs a small part of what those carry
// (docs/firmware.md), so the sketch has its own main() and links nothing of the core.
//
// The frame timer runs on microseconds, not milliseconds: Arduino's millis() advances in
// uneven steps (it skips a count every 42 ms), so 20 of its counts can be shorter than
// the PCA9685's 19.988 ms frame, and two motion steps would land in one servo frame.
#include <avr/eeprom.h>
#include <avr/interrupt.h>
#include <avr/io.h>
#include <util/delay_basic.h>
#include <util/twi.h>

#include "controller.h"
#include "flashstr.h"
#include "motion.h"

#define SERIAL_BAUD 115200
#define I2C_CLOCK_HZ 400000UL
// A PCA9685 transaction takes ~150 µs at 400 kHz; 5 ms means the bus is wedged: the TWI
// is then reset and the transaction fails, which the controller turns into a fault event.
#define I2C_TIMEOUT_US 5000UL

// The serial rings' sizes in bytes (Arduino's names for them); each holds one byte
// less: a full ring and an empty one would look alike otherwise.
#ifndef SERIAL_RX_BUFFER_SIZE
#define SERIAL_RX_BUFFER_SIZE 128
#endif
#ifndef SERIAL_TX_BUFFER_SIZE
#define SERIAL_TX_BUFFER_SIZE 64
#endif
static_assert(F_CPU == 16000000UL, "the clock counts 4 µs ticks of a 16 MHz Uno");
static_assert(SERIAL_RX_BUFFER_SIZE <= 256 && SERIAL_TX_BUFFER_SIZE <= 256, "ring indices are uint8_t");

static uint32_t next_frame_us;

// The next frame is due a whole frame after `now`: after the boot and after each frame.
// Out of line, so that the two share one copy of the 32-bit sum and its stores.
OUT_OF_LINE static void frame_after(uint32_t now) { next_frame_us = now + MOTION_FRAME_MS * 1000UL; }

// The clock: Timer1 counts 4 µs ticks (F_CPU / 64) up to 0xFFFF, its overflow interrupt
// the high half of a 32-bit tick count.
static volatile uint16_t clock_overflows;

ISR(TIMER1_OVF_vect) { clock_overflows++; }

static void clock_begin(void) {
  TCCR1A = 0;  // normal mode, whatever the bootloader left
  TCCR1B = _BV(CS11) | _BV(CS10);
  TIMSK1 = _BV(TOIE1);
}

// Microseconds since the clock began, wrapping at 2^32. An overflow not yet counted
// (its flag set, the interrupt masked here) is counted when the count has already wrapped.
static uint32_t clock_micros(void) {
  const uint8_t sreg = SREG;
  cli();
  uint16_t low = TCNT1;
  uint16_t high = clock_overflows;
  if ((TIFR1 & _BV(TOV1)) && low < 0x8000u) high++;
  SREG = sreg;
  return ((uint32_t)high << 16 | low) * 4u;
}

// The UART at SERIAL_BAUD 8N1 with double speed (U2X), as Arduino's Serial.begin() sets it
// up: the RX interrupt fills one ring, the UDRE interrupt drains the other, so a reply
// waits for the line only when more than a ring's worth of it is still to go.
static volatile uint8_t serial_rx_head, serial_rx_tail, serial_tx_head, serial_tx_tail;
static uint8_t serial_rx_ring[SERIAL_RX_BUFFER_SIZE];
static uint8_t serial_tx_ring[SERIAL_TX_BUFFER_SIZE];

static uint8_t serial_rx_next(uint8_t index) { return (uint8_t)((index + 1u) % SERIAL_RX_BUFFER_SIZE); }
static uint8_t serial_tx_next(uint8_t index) { return (uint8_t)((index + 1u) % SERIAL_TX_BUFFER_SIZE); }

// A byte that finds the ring full is dropped: the main loop learns of it from the count
// (serial_waiting() at the ring's capacity).
ISR(USART_RX_vect) {
  const uint8_t byte = UDR0;
  const uint8_t head = serial_rx_head, next = serial_rx_next(head);
  if (next != serial_rx_tail) {
    serial_rx_ring[head] = byte;
    serial_rx_head = next;
  }
}

ISR(USART_UDRE_vect) {
  uint8_t tail = serial_tx_tail;
  if (tail != serial_tx_head) {
    UDR0 = serial_tx_ring[tail];
    serial_tx_tail = tail = serial_tx_next(tail);
  }
  if (tail == serial_tx_head) UCSR0B = (uint8_t)(UCSR0B & ~_BV(UDRIE0));
}

static void serial_begin(void) {
  UCSR0A = _BV(U2X0);
  UBRR0 = (uint16_t)((F_CPU / 4 / SERIAL_BAUD - 1) / 2);
  UCSR0C = _BV(UCSZ01) | _BV(UCSZ00);
  UCSR0B = _BV(RXEN0) | _BV(TXEN0) | _BV(RXCIE0);
}

// Unsigned throughout: a signed remainder would be a division call, not a mask.
static uint8_t serial_waiting(void) {
  return (uint8_t)((SERIAL_RX_BUFFER_SIZE + (uint16_t)serial_rx_head - serial_rx_tail) % SERIAL_RX_BUFFER_SIZE);
}

static uint8_t serial_read(void) {
  const uint8_t tail = serial_rx_tail;
  const uint8_t byte = serial_rx_ring[tail];
  serial_rx_tail = serial_rx_next(tail);
  return byte;
}

// Waits only while the ring is full; the interrupt sends. Should the interrupt clear
// UDRIE between the read and the write of UCSR0B here, this sets it again, and the
// interrupt then finds the ring empty and clears it.
static void serial_put(char c) {
  const uint8_t head = serial_tx_head, next = serial_tx_next(head);
  while (next == serial_tx_tail) {
  }
  serial_tx_ring[head] = (uint8_t)c;
  serial_tx_head = next;
  UCSR0B = (uint8_t)(UCSR0B | _BV(UDRIE0));
}

static uint8_t eeprom_read(uint16_t address) { return eeprom_read_byte((const uint8_t *)address); }
// update skips bytes that already match: a save rewrites only what changed.
static void eeprom_write(uint16_t address, uint8_t value) { eeprom_update_byte((uint8_t *)address, value); }

// The TWI as a bus master that waits for each step: the firmware is the bus's only
// master and never a slave, and it waits for every transaction anyway, so it needs no
// buffers and no state machine. A failed transaction returns the TWI status of the step
// that failed with I2C_FAILED set, or I2C_TIMED_OUT: never 0, and each tells what went wrong.
#define I2C_TIMED_OUT 0x01  // never a TWI status: its low three bits are always 0
#define I2C_FAILED 0x02

static volatile uint8_t i2c_step_done;

// A bus step has ended (TWINT). The interrupt only tells the waiter: it masks itself and
// writes TWINT as 0, which leaves the flag set and the bus held until the next step.
ISR(TWI_vect) {
  TWCR = (uint8_t)(TWCR & ~(_BV(TWIE) | _BV(TWINT)));
  i2c_step_done = 1;
}

// Waits until the `mask` bits at `address` (i2c_step_done, or a TWI register) read
// `value`; false when they do not within I2C_TIMEOUT_US. One wait for both of the bus's
// waits: the end of a step and the end of a stop condition.
static bool i2c_wait(volatile uint8_t *address, uint8_t mask, uint8_t value) {
  const uint32_t start = clock_micros();
  while ((*address & mask) != value)
    if (clock_micros() - start >= I2C_TIMEOUT_US) return false;
  return true;
}

// The TWI status after one bus step (`control`: TWSTA, TWEA), I2C_TIMED_OUT when the step
// does not end in time. The end is waited for through the interrupt, not by polling
// TWINT: simavr's TWI shows TWINT set again before a step without its interrupt has ended.
static uint8_t i2c_step(uint8_t control) {
  i2c_step_done = 0;
  TWCR = (uint8_t)(control | _BV(TWINT) | _BV(TWEN) | _BV(TWIE));
  return i2c_wait(&i2c_step_done, 1, 1) ? TW_STATUS : I2C_TIMED_OUT;
}

// 0 when a step's status is the one expected, else the transaction's error (see I2C_FAILED).
static uint8_t i2c_error(uint8_t status, uint8_t expected) {
  if (status == expected) return 0;
  return status == I2C_TIMED_OUT ? I2C_TIMED_OUT : (uint8_t)(status | I2C_FAILED);
}

// A start condition and the address byte; 0 when the slave acknowledged it. An
// acknowledged SLA+W may read as a data byte's ACK (simavr's TWI reports it so), and
// Wire's handler takes the two alike: so does this.
static uint8_t i2c_begin(uint8_t address_byte, uint8_t acknowledged) {
  const uint8_t started = i2c_step(_BV(TWSTA));
  if (started != TW_REP_START) {
    const uint8_t error = i2c_error(started, TW_START);
    if (error) return error;
  }
  TWDR = address_byte;
  const uint8_t status = i2c_step(0);
  if (acknowledged == TW_MT_SLA_ACK && status == TW_MT_DATA_ACK) return 0;
  return i2c_error(status, acknowledged);
}

// The stop condition, or after a timeout a reset of the TWI (the next step enables it
// again); returns `error`, I2C_TIMED_OUT when the stop itself times out.
static uint8_t i2c_end(uint8_t error) {
  if (error != I2C_TIMED_OUT) {
    TWCR = _BV(TWINT) | _BV(TWEN) | _BV(TWSTO);
    if (i2c_wait(&TWCR, _BV(TWSTO), 0)) return error;
    error = I2C_TIMED_OUT;
  }
  TWCR = 0;
  return error;
}

// One transaction: the address byte, whose R/W bit says which way, then `length` data
// bytes sent from `bytes` or read into it, each acknowledged but for the last one read.
static uint8_t i2c_transfer(uint8_t address_byte, uint8_t *bytes, uint8_t length) {
  const bool reading = address_byte & TW_READ;
  uint8_t error = i2c_begin(address_byte, reading ? TW_MR_SLA_ACK : TW_MT_SLA_ACK);
  for (uint8_t i = 0; !error && i < length; ++i) {
    uint8_t control = 0, expected = TW_MT_DATA_ACK;
    if (reading) {
      const bool last = i + 1 == length;
      if (!last) control = _BV(TWEA);
      expected = last ? TW_MR_DATA_NACK : TW_MR_DATA_ACK;
    } else {
      TWDR = bytes[i];
    }
    error = i2c_error(i2c_step(control), expected);
    if (!error && reading) bytes[i] = TWDR;
  }
  return i2c_end(error);
}

// `bytes` is only read: a write transaction never stores into it.
static uint8_t i2c_write(uint8_t address, const uint8_t *bytes, uint8_t length) {
  return i2c_transfer((uint8_t)(address << 1 | TW_WRITE), (uint8_t *)bytes, length);
}

// The register pointer in one transaction, then a read of `length` bytes from it in the
// next (the PCA9685 keeps its pointer between the two).
static uint8_t i2c_read(uint8_t address, uint8_t reg, uint8_t *bytes, uint8_t length) {
  static uint8_t pointer;  // static: its address taken, a local would need a stack frame
  pointer = reg;
  const uint8_t error = i2c_write(address, &pointer, 1);
  if (error) return error;
  return i2c_transfer((uint8_t)(address << 1 | TW_READ), bytes, length);
}

// At least `microseconds`: a round of the delay loop is four cycles at 16 MHz, the outer
// loop and interrupts only make it longer.
static void wait_us(uint16_t microseconds) {
  for (; microseconds != 0; microseconds--) _delay_loop_2(4);
}

static void setup() {
  clock_begin();
  sei();
  serial_begin();
  // The bus lines' internal pull-ups, as Wire sets them (SDA and SCL are PC4 and PC5 on
  // the ATmega328P); no prescaler.
  PORTC |= _BV(PORTC4) | _BV(PORTC5);
  TWSR = 0;
  TWBR = (uint8_t)((F_CPU / I2C_CLOCK_HZ - 16) / 2);
  // The controller keeps its own copy: this one is only its source.
  static const controller_io io = {serial_put, {eeprom_read, eeprom_write}, {i2c_write, wait_us, i2c_read}};
  controller_init(&io);
  frame_after(clock_micros());
}

static void loop() {
  // The RX interrupt drops the bytes that find the receive ring full, and only reading
  // frees it: full here means bytes may be missing after those waiting. Every read
  // follows this check, or a read that answered no line (too quick for a byte to come).
  controller_receive_waiting(serial_waiting(), SERIAL_RX_BUFFER_SIZE - 1);
  // Never wait for input: take what has arrived, at most one line per pass, so a
  // burst of lines cannot starve the frame timer.
  while (serial_waiting() != 0) {
    if (controller_receive(serial_read())) break;
  }
  uint32_t now = clock_micros();
  if ((int32_t)(now - next_frame_us) >= 0) {
    // The next frame is a whole frame after this one, also when this one is late (an
    // IK solve, a long reply): late frames are not replayed, since two steps inside one
    // PWM period would reach the servo as one double step, twice the speed limit.
    frame_after(now);
    controller_tick();
  }
}

int main(void) {
  setup();
  for (;;) loop();
}
