#include "cycle_marks.h"

#include <string.h>

static void on_begin(avr_t *avr, avr_io_addr_t addr, uint8_t value, void *param) {
  cycle_marks *marks = param;
  avr->data[addr] = value;  // GPIOR stays a readable register for the firmware
  marks->begin_cycle[value] = avr->cycle;
  marks->open[value] = 1;
}

static void on_end(avr_t *avr, avr_io_addr_t addr, uint8_t value, void *param) {
  cycle_marks *marks = param;
  avr->data[addr] = value;
  if (!marks->open[value]) {
    marks->unmatched_ends++;
    return;
  }
  marks->open[value] = 0;
  samples_add(&marks->samples[value], avr->cycle - marks->begin_cycle[value]);
}

void marks_attach(cycle_marks *marks, avr_t *avr) {
  memset(marks, 0, sizeof *marks);
  marks->avr = avr;
  avr_register_io_write(avr, MARK_GPIOR0_DATA_ADDR, on_begin, marks);
  avr_register_io_write(avr, MARK_GPIOR1_DATA_ADDR, on_end, marks);
}

int marks_any(const cycle_marks *marks) {
  for (int id = 0; id < MARK_REGIONS; id++)
    if (marks->samples[id].count) return 1;
  return 0;
}

const char *marks_region_name(int id, char *buffer, size_t size) {
  static const char *const known[] = {NULL, "line_handler", "ik_solve", "motion_tick"};
  if (id > 0 && id < (int)(sizeof known / sizeof *known)) return known[id];
  snprintf(buffer, size, "region_%d", id);
  return buffer;
}

void marks_write_json(cycle_marks *marks, FILE *out) {
  double cycles_per_us = marks->avr->frequency / 1e6;
  for (int id = 0; id < MARK_REGIONS; id++) {
    if (!marks->samples[id].count) continue;
    char name_buffer[24], extra[24];
    snprintf(extra, sizeof extra, "\"id\":%d", id);
    samples_write_json(out, marks_region_name(id, name_buffer, sizeof name_buffer), extra,
                       &marks->samples[id], cycles_per_us);
  }
}

void marks_free(cycle_marks *marks) {
  for (int id = 0; id < MARK_REGIONS; id++) samples_free(&marks->samples[id]);
}
