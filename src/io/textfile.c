/* Lines, fields and numbers of text tables (textfile.h). */
#include "io/textfile.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

char *atd_tx_next_line(char **p, unsigned *line)
{
    if (**p == '\0') {
        return NULL;
    }
    char *s = *p;
    char *e = s + strcspn(s, "\r\n");
    if (*e == '\r' && e[1] == '\n') {
        *e = '\0';
        *p = e + 2;
    } else if (*e != '\0') {
        *e = '\0';
        *p = e + 1;
    } else {
        *p = e;
    }
    (*line)++;
    return s;
}

int atd_tx_blank(const char *s)
{
    while (*s == ' ' || *s == '\t') {
        s++;
    }
    return *s == '\0' || *s == '#';
}

size_t atd_tx_split(char *s, int commas, char **f, size_t max)
{
    size_t n = 0;
    char *p = s;
    for (;;) {
        while (*p == ' ' || *p == '\t') {
            p++;
        }
        if (!commas && *p == '\0') {
            return n;
        }
        char *start = p;
        while (*p != '\0' && (commas ? *p != ',' : *p != ' ' && *p != '\t')) {
            p++;
        }
        char *end = p;
        while (end > start && (end[-1] == ' ' || end[-1] == '\t')) {
            end--;
        }
        int last = *p == '\0';
        *end = '\0';
        if (n == max) {
            return max + 1;
        }
        f[n++] = start;
        if (last) {
            return n;
        }
        p++;
    }
}

int atd_tx_number(const char *s, double *v)
{
    *v = NAN;
    if (*s == '\0') {
        return 0;
    }
    char *end;
    errno = 0;
    double x = strtod(s, &end);
    if (*end != '\0' || !isfinite(x) || (errno == ERANGE && fabs(x) > 1.0)) {
        return -1;
    }
    *v = x;
    return 1;
}

void atd_tx_shown(const char *s, char *out, size_t len)
{
    size_t i = 0;
    for (; s[i] != '\0' && i + 4 < len && i < 40; i++) {
        out[i] = isprint((unsigned char)s[i]) ? s[i] : '?';
    }
    snprintf(out + i, len - i, "%s", s[i] != '\0' ? "..." : "");
}
