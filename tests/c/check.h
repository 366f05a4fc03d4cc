/* check.h: helpers shared by the memory-safety drivers (make sanitize). Every buffer comes
 * from the heap at exactly the requested size (a zero-size request gives NULL), so ASan and
 * valgrind report any access past it. */
#ifndef IRBF_CHECK_H
#define IRBF_CHECK_H

/* count doubles, uniform in [-span, span), from the generator state *seed. */
double* check_doubles(long count, double span, unsigned* seed);
/* count doubles (ints) equal to value. */
double* check_fill(long count, double value);
int* check_ints(long count, int value);
/* 1 if a and b hold the same count doubles bit for bit (NaN equals NaN). */
int check_same(const double* a, const double* b, long count);
/* Record one expectation; a failed one is printed with its label and the context. */
void check(int ok, const char* what);
/* Name what is being checked (a static string), printed with failures. */
void check_context(const char* context);
/* Count one call into the library under test through `entry`, evaluating `rows` states
 * (1 for a single-state call, the count for a batch). */
void check_called(const char* entry, long rows);
/* Print the driver's summary (checks, failures, calls and rows per entry point); returns
 * the exit status. */
int check_report(const char* driver);

#endif
