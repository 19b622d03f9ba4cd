// Cycle markers: the firmware writes a region id to GPIOR0 when the region begins and
// to GPIOR1 when it ends (firmware/lib/cyclemark); we time the regions in CPU cycles.
#ifndef UNO_SIM_CYCLE_MARKS_H
#define UNO_SIM_CYCLE_MARKS_H

#include <stdio.h>

#include "sample_stats.h"
#include "sim_avr.h"

#define MARK_GPIOR0_DATA_ADDR 0x3E  // I/O 0x1E + 0x20
#define MARK_GPIOR1_DATA_ADDR 0x4A  // I/O 0x2A + 0x20
#define MARK_REGIONS 256

typedef struct {
  avr_t *avr;
  avr_cycle_count_t begin_cycle[MARK_REGIONS];
  uint8_t open[MARK_REGIONS];
  sample_set samples[MARK_REGIONS];
  unsigned long unmatched_ends;
} cycle_marks;

void marks_attach(cycle_marks *marks, avr_t *avr);
int marks_any(const cycle_marks *marks);
// The well-known names (1 line_handler, 2 ik_solve, 3 motion_tick), else "region_<id>".
const char *marks_region_name(int id, char *buffer, size_t size);
void marks_write_json(cycle_marks *marks, FILE *out);
void marks_free(cycle_marks *marks);

#endif
