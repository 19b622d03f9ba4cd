#include "sample_stats.h"

#include <stdlib.h>

void samples_add(sample_set *set, uint64_t value) {
  if (set->count == set->capacity) {
    size_t capacity = set->capacity ? set->capacity * 2 : 256;
    uint64_t *grown = realloc(set->values, capacity * sizeof *grown);
    if (!grown) return;  // a lost sample beats a crashed simulation
    set->values = grown;
    set->capacity = capacity;
  }
  set->values[set->count++] = value;
}

void samples_free(sample_set *set) {
  free(set->values);
  set->values = NULL;
  set->count = set->capacity = 0;
}

static int compare_u64(const void *a, const void *b) {
  uint64_t x = *(const uint64_t *)a, y = *(const uint64_t *)b;
  return (x > y) - (x < y);
}

static uint64_t nearest_rank(const sample_set *set, double fraction) {
  size_t rank = (size_t)(fraction * set->count + 0.999999);
  if (rank < 1) rank = 1;
  if (rank > set->count) rank = set->count;
  return set->values[rank - 1];
}

sample_summary samples_summarize(sample_set *set) {
  sample_summary s = {0};
  if (!set->count) return s;
  qsort(set->values, set->count, sizeof *set->values, compare_u64);
  double sum = 0;
  for (size_t i = 0; i < set->count; i++) sum += (double)set->values[i];
  s.count = set->count;
  s.min = set->values[0];
  s.max = set->values[set->count - 1];
  s.median = nearest_rank(set, 0.5);
  s.p99 = nearest_rank(set, 0.99);
  s.mean = sum / set->count;
  return s;
}

void samples_write_json(FILE *out, const char *name, const char *extra_fields, sample_set *set,
                        double cycles_per_us) {
  sample_summary s = samples_summarize(set);
  fprintf(out,
          "{\"region\":\"%s\"%s%s,\"count\":%zu,\"min_cycles\":%llu,\"median_cycles\":%llu,"
          "\"p99_cycles\":%llu,\"max_cycles\":%llu,\"mean_cycles\":%.1f,"
          "\"median_us\":%.1f,\"p99_us\":%.1f,\"max_us\":%.1f}\n",
          name, extra_fields && *extra_fields ? "," : "", extra_fields ? extra_fields : "", s.count,
          (unsigned long long)s.min, (unsigned long long)s.median, (unsigned long long)s.p99,
          (unsigned long long)s.max, s.mean, s.median / cycles_per_us, s.p99 / cycles_per_us,
          s.max / cycles_per_us);
}
