/* What the readers of text tables share (cycle files, converter tables, engine maps): the
 * lines of a file read whole (infile.h), blank and comment lines, comma- or blank-separated
 * fields, numbers that fill a field, and a field as a message shows it. Internal to the
 * library (not installed). */
#ifndef ATD_IO_TEXTFILE_H
#define ATD_IO_TEXTFILE_H

#include <stddef.h>

/* The next line of the text at *p, NUL-terminated in place with its end of line (LF, CR LF or
 * CR) removed, or NULL at the end; *p moves past it and *line counts the lines returned. */
char *atd_tx_next_line(char **p, unsigned *line);

/* 1 for a line that holds nothing: blanks only, or a comment (its first non-blank is '#'). */
int atd_tx_blank(const char *s);

/* Splits s in place at commas (commas != 0) or, in a file without commas, at runs of blanks,
 * into at most max fields with their blanks trimmed (f[max]); returns their number, or
 * max + 1 when there are more. With commas, "" is one empty field and "a," two. */
size_t atd_tx_split(char *s, int commas, char **f, size_t max);

/* A decimal number that fills the whole (trimmed) field s: 1 with *v its value, finite (one
 * that underflows reads as its subnormal or zero, one that overflows is refused); 0 for an
 * empty field, -1 for anything else, both with *v NAN. */
int atd_tx_number(const char *s, double *v);

/* s as a message shows a field: at most 40 characters, control and other unprintable bytes
 * as '?', "..." when cut; into out[len]. */
void atd_tx_shown(const char *s, char *out, size_t len);

#endif
