#include "uart.h"

#include <avr/interrupt.h>
#include <avr/io.h>

#if (UART_RX_BUFFER & (UART_RX_BUFFER - 1)) || (UART_TX_BUFFER & (UART_TX_BUFFER - 1)) || \
    UART_RX_BUFFER > 256 || UART_TX_BUFFER > 256
#error "UART_RX_BUFFER and UART_TX_BUFFER must be powers of two up to 256"
#endif

static uint8_t rx_ring[UART_RX_BUFFER];
static volatile uint8_t rx_head, rx_tail;
static uint8_t tx_ring[UART_TX_BUFFER];
static volatile uint8_t tx_head, tx_tail;

void uart_begin(uint32_t baud) {
  // Double speed: 115200 baud is then 2.1 % off at 16 MHz instead of 3.5 %.
  UCSR0A = _BV(U2X0);
  uint16_t divider = (uint16_t)((F_CPU / 4 / baud - 1) / 2);
  UBRR0H = (uint8_t)(divider >> 8);
  UBRR0L = (uint8_t)divider;
  UCSR0C = _BV(UCSZ01) | _BV(UCSZ00);  // 8N1
  UCSR0B = _BV(RXEN0) | _BV(TXEN0) | _BV(RXCIE0);
}

ISR(USART_RX_vect) {
  uint8_t byte = UDR0;  // read even when the ring is full: it clears the interrupt
  uint8_t next = (uint8_t)((rx_head + 1) & (UART_RX_BUFFER - 1));
  if (next != rx_tail) {
    rx_ring[rx_head] = byte;
    rx_head = next;
  }
}

int16_t uart_read(void) {
  uint8_t tail = rx_tail;
  if (tail == rx_head) return -1;
  uint8_t byte = rx_ring[tail];
  rx_tail = (uint8_t)((tail + 1) & (UART_RX_BUFFER - 1));
  return byte;
}

ISR(USART_UDRE_vect) {
  uint8_t tail = tx_tail;
  // uart_write() may set UDRIE again just after this emptied the ring.
  if (tail != tx_head) {
    UDR0 = tx_ring[tail];
    tx_tail = tail = (uint8_t)((tail + 1) & (UART_TX_BUFFER - 1));
  }
  if (tail == tx_head) UCSR0B &= (uint8_t)~_BV(UDRIE0);
}

void uart_write(uint8_t byte) {
  // An idle line takes the byte at once.
  if (tx_head == tx_tail && (UCSR0A & _BV(UDRE0))) {
    UDR0 = byte;
    return;
  }
  uint8_t head = tx_head;
  uint8_t next = (uint8_t)((head + 1) & (UART_TX_BUFFER - 1));
  while (next == tx_tail) {
  }
  tx_ring[head] = byte;
  tx_head = next;
  UCSR0B |= _BV(UDRIE0);
}
