// The host side of UART0: stdin/stdout, or a pseudo-terminal created with posix_openpt.
#ifndef UNO_SIM_SERIAL_LINK_H
#define UNO_SIM_SERIAL_LINK_H

#include <stddef.h>
#include <stdint.h>

#define SERIAL_QUEUE_BYTES 8192

typedef struct {
  int in_fd, out_fd;
  int pty_master;               // -1 unless in pty mode
  int open_watch;               // inotify on the terminal side: counts the clients' open/close
  int clients;                  // programs holding the terminal side open
  char pty_path[64];
  int input_closed;             // stdin reached EOF (never in pty mode)
  uint8_t queue[SERIAL_QUEUE_BYTES];  // host bytes not yet given to the AVR
  size_t queue_head, queue_count;
  uint8_t out_buffer[512];
  size_t out_count;
  unsigned long long dropped_out;  // pty output nobody read
} serial_link;

// stdout_fd: where firmware output goes in stdio mode (the simulator keeps fd 1 free of anything else).
int serial_open_stdio(serial_link *link, int stdout_fd);
// Creates the pty; returns 0 or -1 (errno set).
int serial_open_pty(serial_link *link);
// In pty mode: reads the open/close events of the terminal side; returns 1 when a client
// opened it with nobody else holding it since the last call (even if it closed again).
int serial_poll_connection(serial_link *link);
void serial_discard_input(serial_link *link);
void serial_close(serial_link *link);

// Reads what the host has sent, without blocking; waits up to timeout_ms for it when > 0.
void serial_poll_input(serial_link *link, int timeout_ms);
int serial_next_byte(serial_link *link, uint8_t *byte);   // 1 and the byte, or 0 when empty
int serial_peek_byte(const serial_link *link, uint8_t *byte);

void serial_put_byte(serial_link *link, uint8_t byte);
void serial_flush(serial_link *link);

#endif
