/* gc_ini: what both INI loaders (gc_conf, gc_aircraft) need around libinih's ini_parse_stream: a
 * reader that counts lines and catches lines longer than inih's buffer, and the [section] header of a
 * raw line (inih does not tell its handler about a section without keys). */
#ifndef GC_INI_H
#define GC_INI_H

#include <stddef.h>
#include <stdio.h>

typedef struct gc_ini_lines {
    FILE *f;
    int line;      /* number of the line read last, from 1 */
    int too_long;  /* that line was longer than inih's buffer (its rest was consumed) */
    int indented;  /* that line starts with white space (inih reads it as a continuation) */
} gc_ini_lines;

/* fgets for ini_parse_stream: reads the next line into str (num bytes), counts it, and when it is
 * longer than num - 2 characters consumes the rest of it and sets too_long. NULL at the end. */
char *gc_ini_fgets(char *str, int num, gc_ini_lines *r);

/* A [section] header on a raw line: 1 with its name in name (name_len bytes), 0 when the line is no
 * header (a malformed one is left to inih's syntax error), -1 when it is a header not in column 1. */
int gc_ini_header(const char *line, char *name, size_t name_len);

#endif
