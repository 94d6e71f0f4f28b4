#define _POSIX_C_SOURCE 200809L
#include "bench_stats.h"

#include <stdio.h>
#include <stdlib.h>
#include <time.h>

uint64_t bench_now_ns(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (uint64_t)ts.tv_sec * 1000000000ull + (uint64_t)ts.tv_nsec;
}

static int cmp(const void *a, const void *b) {
  const double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

double bench_report(const char *what, const char *unit, double *s, size_t n) {
  qsort(s, n, sizeof(double), cmp);
  const double p50 = s[n / 2], p99 = s[(size_t)(0.99 * (double)(n - 1))], p999 = s[(size_t)(0.999 * (double)(n - 1))];
  printf("%-44s p50 %9.1f  p99 %9.1f  p99.9 %9.1f  max %9.1f %s  (n=%zu)\n", what, p50, p99, p999, s[n - 1], unit, n);
  return p50;
}
