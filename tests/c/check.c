/* check.c: see check.h. */
#include "check.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define MAX_ENTRIES 64

static int failures = 0;
static long checks = 0;
static const char* entry_names[MAX_ENTRIES];
static long entry_calls[MAX_ENTRIES];
static long entry_rows[MAX_ENTRIES];
static int entries = 0;
static const char* current = "";

static void* exact(long count, size_t size)
{
    if (count <= 0) return NULL;
    void* p = malloc(size * (size_t)count);
    if (!p) {
        fprintf(stderr, "out of memory\n");
        exit(2);
    }
    return p;
}

double* check_doubles(long count, double span, unsigned* seed)
{
    double* p = exact(count, sizeof(double));
    for (long i = 0; i < count; ++i) {
        *seed = *seed * 1103515245u + 12345u;
        p[i] = ((double)(*seed >> 8) / 16777216.0 * 2.0 - 1.0) * span;
    }
    return p;
}

double* check_fill(long count, double value)
{
    double* p = exact(count, sizeof(double));
    for (long i = 0; i < count; ++i) p[i] = value;
    return p;
}

int* check_ints(long count, int value)
{
    int* p = exact(count, sizeof(int));
    for (long i = 0; i < count; ++i) p[i] = value;
    return p;
}

int check_same(const double* a, const double* b, long count)
{
    return count <= 0 || memcmp(a, b, sizeof(double) * (size_t)count) == 0;
}

void check(int ok, const char* what)
{
    ++checks;
    if (!ok) {
        fprintf(stderr, "FAIL [%s]: %s\n", current, what);
        ++failures;
    }
}

void check_context(const char* context) { current = context; }

void check_called(const char* entry, long rows)
{
    int i = 0;
    while (i < entries && strcmp(entry_names[i], entry) != 0) ++i;
    if (i == MAX_ENTRIES) return;
    if (i == entries) {
        entry_names[entries++] = entry;
        entry_calls[i] = entry_rows[i] = 0;
    }
    entry_calls[i] += 1;
    entry_rows[i] += rows;
}

int check_report(const char* driver)
{
    long calls = 0, rows = 0;
    for (int i = 0; i < entries; ++i) calls += entry_calls[i], rows += entry_rows[i];
    printf("%s: %ld checks, %d failures; %d entry points, %ld calls, %ld states "
           "(calls/states):", driver, checks, failures, entries, calls, rows);
    for (int i = 0; i < entries; ++i)
        printf(" %s %ld/%ld", entry_names[i], entry_calls[i], entry_rows[i]);
    printf("\n");
    return failures != 0;
}
