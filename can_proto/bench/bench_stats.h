/* Percentiles of a sample set for the can_proto benches (p50/p99/p99.9/max). */
#ifndef TAO_CAN_BENCH_STATS_H
#define TAO_CAN_BENCH_STATS_H
#include <stddef.h>
#include <stdint.h>
uint64_t bench_now_ns(void);
/* Prints p50/p99/p99.9/max of the samples (sorted in place); returns the p50. */
double bench_report(const char *what, const char *unit, double *samples, size_t n);
#endif
