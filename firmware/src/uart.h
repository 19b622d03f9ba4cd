// USART0 at a fixed baud rate: interrupt-driven receive and transmit rings, byte at a
// time. Replaces Arduino's HardwareSerial, whose Print class and stream machinery the
// firmware never needed.
#ifndef HUEPICK_UART_H
#define HUEPICK_UART_H

#include <stdint.h>

// Ring sizes, powers of two (Arduino's defaults).
#ifndef UART_RX_BUFFER
#define UART_RX_BUFFER 64
#endif
#ifndef UART_TX_BUFFER
#define UART_TX_BUFFER 64
#endif

void uart_begin(uint32_t baud);
// The next received byte, or -1 when none is waiting.
int16_t uart_read(void);
// Queues one byte; waits only while the transmit ring is full.
void uart_write(uint8_t byte);

#endif
