// Growable set of cycle counts with order statistics, for benchmark reports.
#ifndef UNO_SIM_SAMPLE_STATS_H
#define UNO_SIM_SAMPLE_STATS_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

typedef struct {
  uint64_t *values;
  size_t count, capacity;
} sample_set;

void samples_add(sample_set *set, uint64_t value);
void samples_free(sample_set *set);

typedef struct {
  size_t count;
  uint64_t min, median, p99, max;
  double mean;
} sample_summary;

// Nearest-rank percentiles; sorts the set in place.
sample_summary samples_summarize(sample_set *set);

// One JSON line: {"region":NAME,<extra>,"count":..,"median_cycles":..,..,"median_us":..}
void samples_write_json(FILE *out, const char *name, const char *extra_fields, sample_set *set,
                        double cycles_per_us);

#endif
