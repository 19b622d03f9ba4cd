// uno-sim: an Arduino Uno (ATmega328P, 16 MHz) in simavr with a PCA9685 on its I2C bus.
// UART0 goes to stdin/stdout or to a fresh pseudo-terminal; pulses go to an optional trace.
#define _GNU_SOURCE
#include <errno.h>
#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "avr_twi.h"
#include "avr_uart.h"
#include "cycle_marks.h"
#include "eeprom_model.h"
#include "pca9685.h"
#include "sample_stats.h"
#include "serial_link.h"
#include "sim_options.h"
#include "sim_avr.h"
#include "sim_elf.h"

enum {
  EXIT_IDLE = 0,
  EXIT_USAGE = 2,
  EXIT_ELF = 3,
  EXIT_FIRMWARE_CRASH = 4,
  EXIT_TIME_LIMIT = 5,
  EXIT_IO = 6,
  EXIT_POWER_CUT = 7,
  EXIT_SIGNAL_BASE = 128,
};

// ATmega328P data-space addresses of the USART0 registers we read for pacing.
// `out 0x3E, Rr` and `out 0x3D, Rr` (SPH, SPL), Rr masked out.
#define OUT_SPH_OPCODE 0xBE0E
#define OUT_SPL_OPCODE 0xBE0D
#define UCSR0A_ADDR 0xC0
#define UCSR0B_ADDR 0xC1
#define UBRR0L_ADDR 0xC4
#define UBRR0H_ADDR 0xC5
#define U2X0_BIT 1
#define RXEN0_BIT 4
#define RAMEND_328P 0x08FF
#define RAMSTART_328P 0x0100
#define TWCR_ADDR 0xBC
#define TWEN_BIT 2
#define RESET_LOOP_LIMIT 3
#define POLL_EVERY_CYCLES 4096
#define AUTO_RESET_PAUSE_MS 50


typedef struct {
  sim_options opt;
  avr_t *avr;
  elf_firmware_t firmware;
  serial_link link;
  pca9685 pca;
  cycle_marks marks;
  avr_irq_t *uart_input, *twi_input;
  FILE *trace;
  FILE *uart_log;
  char rx_line[1024];
  size_t rx_line_len;

  int uart_xoff;
  avr_cycle_count_t last_activity_cycle;
  avr_cycle_count_t rx_enabled_cycle;
  int banner_seen;              // the firmware finished its first output line
  // Replies are counted, not paired: a firmware may answer an overlong line before its '\n'.
  unsigned long lines_sent, replies_seen;
  avr_cycle_count_t line_sent_cycle;
  char out_line[2048];  // the longest reply, {"cmd":"get"}, is about 1 KB
  size_t out_line_len;
  int out_line_has_ok;

  int latency_pending;
  sample_set line_to_pulse;
  // The move starts when the firmware first writes the PWM registers after the line; the
  // output changes by a whole count only once the eased start has covered one step.
  int write_latency_pending;
  sample_set line_to_write;
  unsigned resets;               // the firmware jumped to 0 by itself
  unsigned external_resets;      // SIGUSR1 or a client opening the pty
  avr_cycle_count_t cycles_before_resets;
  uint16_t min_sp;
  unsigned long long rx_bytes, tx_bytes, pulse_changes;
  int pca_was_absent;           // in the --pca-absent window at the last bus event
  eeprom_model eeprom;
  avr_io_write_t twi_control_write;  // simavr's TWCR handler, which a wedged bus holds back
  void *twi_control_param;
} simulator;

static volatile sig_atomic_t stop_signal, reset_signal;

static void on_signal(int signo) { stop_signal = signo; }

static void on_reset_signal(int signo) {
  (void)signo;
  reset_signal = 1;
}

static int simavr_verbose;

static void quiet_logger(avr_t *avr, const int level, const char *format, va_list ap) {
  (void)avr;
  if (level <= LOG_ERROR || simavr_verbose) vfprintf(stderr, format, ap);
}

static void no_sleep(avr_t *avr, avr_cycle_count_t how_long) {
  (void)avr;
  (void)how_long;  // pacing is ours: fast in stdio mode, wall-clock in pty mode
}

// Simulated time since the simulator started: simavr's own counter restarts at every reset.
static avr_cycle_count_t sim_now(const simulator *sim) { return sim->cycles_before_resets + sim->avr->cycle; }

static double cycles_to_us(const simulator *sim, avr_cycle_count_t cycles) {
  return cycles * 1e6 / sim->avr->frequency;
}

static avr_cycle_count_t ms_to_cycles(const simulator *sim, double ms) {
  return (avr_cycle_count_t)(ms * sim->avr->frequency / 1000.0);
}

// ---- PCA9685 on the TWI bus -------------------------------------------------

static void on_pulse_change(void *context, int channel, double pulse_us) {
  simulator *sim = context;
  avr_cycle_count_t now = sim_now(sim);
  sim->pulse_changes++;
  sim->last_activity_cycle = now;
  if (sim->latency_pending) {
    samples_add(&sim->line_to_pulse, now - sim->line_sent_cycle);
    sim->latency_pending = 0;
  }
  if (sim->trace) {
    fprintf(sim->trace, "%llu,%d,%.2f\n", (unsigned long long)(cycles_to_us(sim, now)), channel, pulse_us);
    fflush(sim->trace);
  }
}

static void twi_reply(simulator *sim, uint8_t condition, uint8_t address, uint8_t data) {
  avr_raise_irq(sim->twi_input, avr_twi_irq_msg(condition, address, data));
}

// simavr expects the slave's ACK (or read data) synchronously, from inside this callback.
static void on_twi_output(avr_irq_t *irq, uint32_t value, void *param) {
  (void)irq;
  simulator *sim = param;
  avr_twi_msg_irq_t message;
  message.u.v = value;
  uint8_t condition = message.u.twi.msg, address = message.u.twi.addr, data = message.u.twi.data;
  int absent = sim_window_contains(&sim->opt.pca_absent, cycles_to_us(sim, sim_now(sim)) / 1000.0);
  if (absent && !sim->pca_was_absent) sim->pca.selected = 0;  // a transfer cut off: nothing latched
  sim->pca_was_absent = absent;
  if (absent) return;  // nobody pulls SDA low: every byte is NACKed

  if (condition & TWI_COND_STOP) {
    if (pca_bus_stop(&sim->pca) && sim->write_latency_pending) {
      samples_add(&sim->line_to_write, sim_now(sim) - sim->line_sent_cycle);
      sim->write_latency_pending = 0;
    }
  }
  if (condition & TWI_COND_START) {
    if (pca_bus_start(&sim->pca, address)) twi_reply(sim, TWI_COND_ACK, address, 1);
  } else if (condition & TWI_COND_WRITE) {
    if (pca_bus_write(&sim->pca, data)) twi_reply(sim, TWI_COND_ACK, address, 1);
  } else if ((condition & TWI_COND_READ) && sim->pca.selected && sim->pca.reading) {
    twi_reply(sim, TWI_COND_READ, address, pca_bus_read(&sim->pca));
  }
}

// SDA held low: the TWI can neither send a START nor clock a byte, and never sets TWINT.
// While the bus is wedged the TWI sees itself disabled; its first write after that
// enables it again from idle, as the AVR's TWI is after Wire's timeout reset.
static void on_twi_control_write(avr_t *avr, avr_io_addr_t addr, uint8_t value, void *param) {
  simulator *sim = param;
  if (sim_window_contains(&sim->opt.sda_low, cycles_to_us(sim, sim_now(sim)) / 1000.0)) value &= (uint8_t)~(1 << TWEN_BIT);
  sim->twi_control_write(avr, addr, value, sim->twi_control_param);
}

// ---- UART0 ------------------------------------------------------------------

// One JSON line per complete UART line: {"t_us":..,"dir":"rx"|"tx","line":"..."}, with the
// simulated time its '\n' crossed the UART; lines longer than the buffer are cut short.
static void log_uart_line(simulator *sim, const char *direction, const char *text, size_t length) {
  if (!sim->uart_log) return;
  fprintf(sim->uart_log, "{\"t_us\":%.1f,\"dir\":\"%s\",\"line\":\"", cycles_to_us(sim, sim_now(sim)), direction);
  for (size_t i = 0; i < length; i++) {
    unsigned char c = (unsigned char)text[i];
    if (c == '"' || c == '\\') fprintf(sim->uart_log, "\\%c", c);
    else if (c < 0x20 || c >= 0x7F) fprintf(sim->uart_log, "\\u%04x", c);
    else fputc(c, sim->uart_log);
  }
  fputs("\"}\n", sim->uart_log);
  fflush(sim->uart_log);
}

static void on_output_line(simulator *sim) {
  log_uart_line(sim, "tx", sim->out_line, sim->out_line_len);
  if (!sim->banner_seen) sim->banner_seen = 1;
  if (sim->out_line_has_ok) sim->replies_seen++;
  sim->out_line_len = 0;
  sim->out_line_has_ok = 0;
}

static void on_uart_output(avr_irq_t *irq, uint32_t value, void *param) {
  (void)irq;
  simulator *sim = param;
  uint8_t byte = (uint8_t)value;
  sim->tx_bytes++;
  sim->last_activity_cycle = sim_now(sim);
  // The '\n' goes to the host at once: the line is logged first, so a host that has read a
  // reply finds it in the UART log.
  if (byte == '\n') {
    on_output_line(sim);
    serial_put_byte(&sim->link, byte);
    return;
  }
  serial_put_byte(&sim->link, byte);
  if (sim->out_line_len + 1 < sizeof sim->out_line) {
    sim->out_line[sim->out_line_len++] = (char)byte;
    sim->out_line[sim->out_line_len] = 0;
    if (sim->out_line_len >= 5 && !sim->out_line_has_ok &&
        memcmp(sim->out_line + sim->out_line_len - 5, "\"ok\":", 5) == 0)
      sim->out_line_has_ok = 1;
  }
}

static void on_uart_xon(avr_irq_t *irq, uint32_t value, void *param) {
  (void)irq;
  (void)value;
  ((simulator *)param)->uart_xoff = 0;
}

static void on_uart_xoff(avr_irq_t *irq, uint32_t value, void *param) {
  (void)irq;
  ((simulator *)param)->uart_xoff = value != 0;
}

// One frame of 11 bits at the baud rate the firmware programmed, matching simavr's own
// receive pacing, so its 64-byte FIFO never fills and a byte is never dropped.
static avr_cycle_count_t uart_byte_cycles(const simulator *sim) {
  const uint8_t *d = sim->avr->data;
  unsigned ubrr = d[UBRR0L_ADDR] | ((d[UBRR0H_ADDR] & 0x0F) << 8);
  unsigned divisor = (d[UCSR0A_ADDR] & (1 << U2X0_BIT)) ? 8 : 16;
  double baud = (double)sim->avr->frequency / (divisor * (ubrr + 1.0));
  return (avr_cycle_count_t)(sim->avr->frequency * 11.0 / baud) + 1;
}

static int awaiting_reply(const simulator *sim) {
  return sim->opt.wait_reply && !sim->link.pty_path[0] && sim->replies_seen < sim->lines_sent;
}

static int input_allowed(simulator *sim) {
  avr_t *avr = sim->avr;
  if (!(avr->data[UCSR0B_ADDR] & (1 << RXEN0_BIT))) {
    sim->rx_enabled_cycle = 0;
    return 0;  // bytes sent now would be lost, as on a real board
  }
  if (!sim->rx_enabled_cycle) sim->rx_enabled_cycle = sim_now(sim);
  if (!sim->banner_seen && sim_now(sim) - sim->rx_enabled_cycle < ms_to_cycles(sim, sim->opt.boot_wait_ms))
    return 0;
  if (sim->uart_xoff) return 0;
  if (awaiting_reply(sim)) {
    if (sim_now(sim) - sim->line_sent_cycle < ms_to_cycles(sim, sim->opt.reply_timeout_ms)) return 0;
    sim->replies_seen = sim->lines_sent;  // no reply in time: do not stall the host forever
  }
  return 1;
}

static avr_cycle_count_t feed_uart(avr_t *avr, avr_cycle_count_t when, void *param) {
  (void)avr;
  simulator *sim = param;
  uint8_t byte;
  if (input_allowed(sim) && serial_next_byte(&sim->link, &byte)) {
    sim->rx_bytes++;
    sim->last_activity_cycle = sim_now(sim);
    avr_raise_irq(sim->uart_input, byte);
    if (byte != '\n' && sim->rx_line_len < sizeof sim->rx_line) sim->rx_line[sim->rx_line_len++] = (char)byte;
    if (byte == '\n') {
      log_uart_line(sim, "rx", sim->rx_line, sim->rx_line_len);
      sim->rx_line_len = 0;
      sim->line_sent_cycle = sim_now(sim);
      sim->latency_pending = 1;
      sim->write_latency_pending = 1;
      sim->lines_sent++;
    }
  }
  return when + uart_byte_cycles(sim);
}

// A jump to 0 keeps our cycle timers, avr_reset() drops them: cancel first, never run two.
static void restart_uart_feed(simulator *sim) {
  avr_cycle_timer_cancel(sim->avr, feed_uart, sim);
  avr_cycle_timer_register(sim->avr, 1000, feed_uart, sim);
}

// ---- setup ------------------------------------------------------------------

static int load_firmware(simulator *sim) {
  memset(&sim->firmware, 0, sizeof sim->firmware);
  if (access(sim->opt.firmware_path, R_OK) != 0 ||
      elf_read_firmware(sim->opt.firmware_path, &sim->firmware) != 0) {
    fprintf(stderr, "uno-sim: cannot load ELF '%s'\n", sim->opt.firmware_path);
    return -1;
  }
  if (!sim->firmware.mmcu[0]) strcpy(sim->firmware.mmcu, "atmega328p");
  if (!sim->firmware.frequency) sim->firmware.frequency = 16000000;
  sim->avr = avr_make_mcu_by_name(sim->firmware.mmcu);
  if (!sim->avr) {
    fprintf(stderr, "uno-sim: simavr knows no MCU '%s'\n", sim->firmware.mmcu);
    return -1;
  }
  if (sim->opt.flash_kb) sim->avr->flashend = sim->opt.flash_kb * 1024u - 1;  // before avr_init sizes the flash
  uint32_t flash_size = sim->avr->flashend + 1;
  if (sim->firmware.flashsize > flash_size) {  // simavr would abort() on it
    fprintf(stderr, "uno-sim: '%s' needs %u bytes of flash; the %s has %u\n", sim->opt.firmware_path,
            sim->firmware.flashsize, sim->firmware.mmcu, flash_size);
    return -1;
  }
  avr_init(sim->avr);
  avr_load_firmware(sim->avr, &sim->firmware);
  sim->avr->frequency = sim->firmware.frequency;
  sim->avr->sleep = no_sleep;
  sim->avr->log = sim->opt.verbose ? LOG_TRACE : LOG_ERROR;
  return 0;
}

static void wire_peripherals(simulator *sim) {
  avr_t *avr = sim->avr;
  uint32_t uart_flags = 0;  // no stdio echo, no usleep on RX polling
  avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS('0'), &uart_flags);
  sim->uart_input = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT);
  avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT), on_uart_output, sim);
  avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XON), on_uart_xon, sim);
  avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XOFF), on_uart_xoff, sim);

  // simavr 1.6 names the 328P's TWI 0, not '0'.
  sim->twi_input = avr_io_getirq(avr, AVR_IOCTL_TWI_GETIRQ(0), TWI_IRQ_INPUT);
  avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_TWI_GETIRQ(0), TWI_IRQ_OUTPUT), on_twi_output, sim);
  pca_init(&sim->pca, (uint8_t)sim->opt.pca_address, on_pulse_change, sim);
  sim->twi_control_write = avr->io[AVR_DATA_TO_IO(TWCR_ADDR)].w.c;
  sim->twi_control_param = avr->io[AVR_DATA_TO_IO(TWCR_ADDR)].w.param;
  avr->io[AVR_DATA_TO_IO(TWCR_ADDR)].w.c = on_twi_control_write;
  avr->io[AVR_DATA_TO_IO(TWCR_ADDR)].w.param = sim;

  marks_attach(&sim->marks, avr);
  restart_uart_feed(sim);
}

// ---- run --------------------------------------------------------------------

static double wall_us_since(const struct timespec *start) {
  struct timespec now;
  clock_gettime(CLOCK_MONOTONIC, &now);
  return (now.tv_sec - start->tv_sec) * 1e6 + (now.tv_nsec - start->tv_nsec) / 1e3;
}

static const char *exit_reason(int code) {
  switch (code) {
    case EXIT_IDLE: return "idle";
    case EXIT_FIRMWARE_CRASH: return "firmware_crash";
    case EXIT_TIME_LIMIT: return "time_limit";
    case EXIT_POWER_CUT: return "power_cut";
    default: return code >= EXIT_SIGNAL_BASE ? "signal" : "error";
  }
}

static void sleep_ms(int ms) {
  struct timespec pause = {.tv_sec = ms / 1000, .tv_nsec = (ms % 1000) * 1000000L};
  nanosleep(&pause, NULL);
}

// What a DTR pulse or the reset button does: the AVR restarts from its reset vector with
// its I/O registers at their reset values and RAM cleared, its EEPROM kept; the PCA9685 is a
// separate chip and keeps its registers and outputs. Input in flight is the host's to resend.
static void reset_avr(simulator *sim) {
  sim->cycles_before_resets += sim->avr->cycle;  // avr_reset() zeroes the cycle counter
  avr_cycle_count_t eeprom_write_left = eeprom_model_before_reset(&sim->eeprom);
  avr_reset(sim->avr);
  eeprom_model_after_reset(&sim->eeprom, eeprom_write_left);
  memset(sim->avr->data + sim->avr->ioend + 1, 0, sim->avr->ramend - sim->avr->ioend);
  sim->external_resets++;
  restart_uart_feed(sim);
}

// Input waits for the new boot's banner; a line sent before the reset gets no reply.
static void forget_link_state(simulator *sim) {
  sim->banner_seen = 0;
  sim->replies_seen = sim->lines_sent;
  sim->uart_xoff = 0;
  sim->latency_pending = 0;
  sim->write_latency_pending = 0;
  sim->rx_enabled_cycle = 0;
  sim->out_line_len = 0;
  sim->out_line_has_ok = 0;
}

// Opening an Uno's port pulses DTR, which resets the board; a client that opens the pty
// gets the same: a fresh boot after a short bootloader-like pause, so it never misses
// the banner (pyserial flushes its input right after open).
static void auto_reset(simulator *sim, int first_connection) {
  sleep_ms(AUTO_RESET_PAUSE_MS);
  if (!first_connection) reset_avr(sim);
  serial_discard_input(&sim->link);
  forget_link_state(sim);
}

static int wait_for_first_client(simulator *sim) {
  while (!serial_poll_connection(&sim->link)) {
    if (stop_signal) return EXIT_SIGNAL_BASE + stop_signal;
    sleep_ms(5);
  }
  auto_reset(sim, 1);
  return -1;
}

static int run(simulator *sim) {
  avr_t *avr = sim->avr;
  int pty = sim->link.pty_master >= 0;
  if (pty) {
    int code = wait_for_first_client(sim);
    if (code >= 0) return code;
  }
  struct timespec wall_start;
  clock_gettime(CLOCK_MONOTONIC, &wall_start);
  avr_cycle_count_t time_limit = sim->opt.time_limit_s > 0 ? ms_to_cycles(sim, sim->opt.time_limit_s * 1000) : 0;
  avr_cycle_count_t idle_cycles = ms_to_cycles(sim, sim->opt.idle_ms);
  // Checked to the instruction: the poll below comes no later than the cut.
  avr_cycle_count_t power_cut = sim->opt.power_cut_at_ms >= 0 ? ms_to_cycles(sim, sim->opt.power_cut_at_ms) : 0;
  avr_cycle_count_t next_poll = 0, pace_origin_cycle = sim_now(sim);
  int started = 0, connected = 1;
  sim->min_sp = RAMEND_328P;

  // The stack pointer is two I/O bytes, written high then low (`out SPH` .. `out SPL`, with
  // interrupts off): between the two it is neither the old nor the new pointer, so it is not
  // sampled there.
  int sp_half_written = 0;
  for (;;) {
    const avr_flashaddr_t pc_before = avr->pc;
    int state = avr_run(avr);
    if (state == cpu_Done) {
      fprintf(stderr, "uno-sim: firmware halted (interrupts off and sleeping)\n");
      return sim->resets ? EXIT_FIRMWARE_CRASH : EXIT_IDLE;
    }
    if (state == cpu_Crashed) {
      fprintf(stderr, "uno-sim: firmware crashed at pc 0x%04x\n", avr->pc);
      return EXIT_FIRMWARE_CRASH;
    }
    if (avr->pc == 0 && started) {
      sim->resets++;
      fprintf(stderr, "uno-sim: firmware reset at %.0f us\n", cycles_to_us(sim, sim_now(sim)));
      if (sim->resets >= RESET_LOOP_LIMIT) return EXIT_FIRMWARE_CRASH;
      sim->banner_seen = 0;
      restart_uart_feed(sim);
    }
    started = 1;
    if (pc_before < avr->flashend) {
      const uint16_t opcode = (uint16_t)(avr->flash[pc_before] | avr->flash[pc_before + 1] << 8);
      if ((opcode & 0xFE0F) == OUT_SPH_OPCODE) sp_half_written = 1;
      else if ((opcode & 0xFE0F) == OUT_SPL_OPCODE) sp_half_written = 0;
    }
    uint16_t sp = avr->data[R_SPL] | (avr->data[R_SPH] << 8);
    if (!sp_half_written && sp < sim->min_sp && sp >= RAMSTART_328P) sim->min_sp = sp;

    if (sim_now(sim) < next_poll) continue;
    if (sim->opt.power_cut_at_ms >= 0 && sim_now(sim) >= power_cut) return EXIT_POWER_CUT;
    next_poll = sim_now(sim) + POLL_EVERY_CYCLES;
    if (sim->opt.power_cut_at_ms >= 0 && power_cut < next_poll && power_cut > sim_now(sim)) next_poll = power_cut;
    if (stop_signal) return EXIT_SIGNAL_BASE + stop_signal;
    if (reset_signal) {
      reset_signal = 0;
      fprintf(stderr, "uno-sim: external reset at %.0f us\n", cycles_to_us(sim, sim_now(sim)));
      reset_avr(sim);
      forget_link_state(sim);
      started = 0;
      continue;
    }
    if (time_limit && sim_now(sim) >= time_limit) return EXIT_TIME_LIMIT;

    if (pty) {
      if (serial_poll_connection(&sim->link)) {
        auto_reset(sim, 0);
        started = 0;
        clock_gettime(CLOCK_MONOTONIC, &wall_start);
        pace_origin_cycle = sim_now(sim);
      }
      connected = sim->link.clients > 0;
    }
    int wait_ms = 0;
    if (sim->opt.realtime) {
      double ahead_us = cycles_to_us(sim, sim_now(sim) - pace_origin_cycle) - wall_us_since(&wall_start);
      if (ahead_us > 2000) wait_ms = (int)(ahead_us / 1000);
    }
    if (pty && !connected) {
      if (wait_ms) sleep_ms(wait_ms);  // a hung-up pty polls readable at once: plain sleep
    } else if (sim->link.queue_count < SERIAL_QUEUE_BYTES / 2 || wait_ms) {
      serial_poll_input(&sim->link, wait_ms);
    }
    serial_flush(&sim->link);

    if (sim->link.input_closed && !sim->link.queue_count && !awaiting_reply(sim) &&
        sim_now(sim) - sim->last_activity_cycle >= idle_cycles)
      return sim->resets ? EXIT_FIRMWARE_CRASH : EXIT_IDLE;
  }
}

static void write_stats(simulator *sim, int code) {
  FILE *out = stderr;
  if (sim->opt.stats_path) {
    out = fopen(sim->opt.stats_path, "w");
    if (!out) {
      fprintf(stderr, "uno-sim: cannot write stats '%s': %s\n", sim->opt.stats_path, strerror(errno));
      return;
    }
  } else if (!marks_any(&sim->marks)) {
    return;
  }
  marks_write_json(&sim->marks, out);
  if (sim->opt.stats_path) {
    double cycles_per_us = sim->avr->frequency / 1e6;
    if (sim->line_to_pulse.count)
      samples_write_json(out, "line_to_pulse", NULL, &sim->line_to_pulse, cycles_per_us);
    if (sim->line_to_write.count)
      samples_write_json(out, "line_to_write", NULL, &sim->line_to_write, cycles_per_us);
    unsigned static_ram = sim->firmware.datasize + sim->firmware.bsssize;
    fprintf(out,
            "{\"summary\":true,\"exit\":%d,\"reason\":\"%s\",\"sim_us\":%.0f,\"cycles\":%llu,"
            "\"resets\":%u,\"external_resets\":%u,\"uart_rx_bytes\":%llu,\"uart_tx_bytes\":%llu,\"uart_tx_dropped\":%llu,\"pulse_changes\":%llu,"
            "\"i2c_transfers\":%u,\"flash_bytes\":%u,\"static_ram_bytes\":%u,\"min_sp\":%u,"
            "\"stack_peak_bytes\":%u,\"ram_free_at_peak\":%d,\"unmatched_mark_ends\":%lu}\n",
            code, exit_reason(code), cycles_to_us(sim, sim_now(sim)), (unsigned long long)sim_now(sim),
            sim->resets, sim->external_resets, sim->rx_bytes, sim->tx_bytes, sim->link.dropped_out, sim->pulse_changes, sim->pca.transfers,
            sim->firmware.flashsize, static_ram, sim->min_sp, RAMEND_328P - sim->min_sp,
            (int)sim->min_sp + 1 - (int)(RAMSTART_328P + static_ram), sim->marks.unmatched_ends);
    fclose(out);
  }
}

int main(int argc, char **argv) {
  static simulator sim;
  if (sim_parse_options(argc, argv, &sim.opt) != 0) {
    sim_usage(stderr);
    return EXIT_USAGE;
  }
  simavr_verbose = sim.opt.verbose;
  avr_global_logger_set(quiet_logger);

  // Firmware output owns stdout; anything else that prints (simavr included) lands on stderr.
  fflush(stdout);
  int firmware_stdout = dup(STDOUT_FILENO);
  dup2(STDERR_FILENO, STDOUT_FILENO);

  if (load_firmware(&sim) != 0) return EXIT_ELF;

  eeprom_model_attach(&sim.eeprom, sim.avr);
  if (sim.opt.eeprom_path) {
    // A saved image survives the run like a real chip's EEPROM; without one it starts erased.
    if (eeprom_model_load(&sim.eeprom, sim.opt.eeprom_path) != 0) {
      fprintf(stderr, "uno-sim: '%s' is not a 1024-byte EEPROM image\n", sim.opt.eeprom_path);
      return EXIT_IO;
    }
    // Known at once, not after a run whose `save` said ok: the image could not be kept.
    if (eeprom_model_save(&sim.eeprom, sim.opt.eeprom_path) != 0) {
      fprintf(stderr, "uno-sim: cannot write EEPROM '%s': %s\n", sim.opt.eeprom_path, strerror(errno));
      return EXIT_IO;
    }
  }
  if (sim.opt.trace_path) {
    sim.trace = fopen(sim.opt.trace_path, "w");
    if (!sim.trace) {
      fprintf(stderr, "uno-sim: cannot write trace '%s': %s\n", sim.opt.trace_path, strerror(errno));
      return EXIT_IO;
    }
    fprintf(sim.trace, "t_us,channel,pulse_us\n");
    fflush(sim.trace);
  }
  if (sim.opt.uart_log_path && !(sim.uart_log = fopen(sim.opt.uart_log_path, "w"))) {
    fprintf(stderr, "uno-sim: cannot write UART log '%s': %s\n", sim.opt.uart_log_path, strerror(errno));
    return EXIT_IO;
  }
  if (sim.opt.use_pty) {
    if (serial_open_pty(&sim.link) != 0) {
      fprintf(stderr, "uno-sim: cannot create a pseudo-terminal: %s\n", strerror(errno));
      return EXIT_IO;
    }
    dprintf(firmware_stdout, "{\"port\":\"%s\"}\n", sim.link.pty_path);
  } else {
    serial_open_stdio(&sim.link, firmware_stdout);
  }

  struct sigaction action = {.sa_handler = on_signal};
  sigemptyset(&action.sa_mask);
  sigaction(SIGINT, &action, NULL);
  sigaction(SIGTERM, &action, NULL);
  sigaction(SIGHUP, &action, NULL);
  struct sigaction reset_action = {.sa_handler = on_reset_signal, .sa_flags = SA_RESTART};
  sigemptyset(&reset_action.sa_mask);
  sigaction(SIGUSR1, &reset_action, NULL);
  signal(SIGPIPE, SIG_IGN);

  wire_peripherals(&sim);
  int code = run(&sim);

  serial_close(&sim.link);
  if (code == EXIT_POWER_CUT)
    fprintf(stderr, "uno-sim: power cut at %.0f us\n", cycles_to_us(&sim, sim_now(&sim)));
  if (sim.opt.eeprom_path && eeprom_model_save(&sim.eeprom, sim.opt.eeprom_path) != 0) {
    fprintf(stderr, "uno-sim: cannot save EEPROM to '%s': %s\n", sim.opt.eeprom_path, strerror(errno));
    code = EXIT_IO;
  }
  write_stats(&sim, code);
  int static_end = RAMSTART_328P + sim.firmware.datasize + sim.firmware.bsssize;
  if (sim.min_sp + 1 < static_end)
    fprintf(stderr, "uno-sim: the stack grew %d bytes into .data/.bss (stack overflow)\n", static_end - sim.min_sp - 1);
  if (sim.trace) fclose(sim.trace);
  if (sim.uart_log) fclose(sim.uart_log);
  if (code == EXIT_TIME_LIMIT) fprintf(stderr, "uno-sim: simulated time limit reached\n");
  marks_free(&sim.marks);
  samples_free(&sim.line_to_pulse);
  samples_free(&sim.line_to_write);
  avr_terminate(sim.avr);
  return code;
}
