/* The text-table helpers the cycle, converter-table and engine-map readers share
 * (src/io/textfile.h): the three ends of a line, blank and comment lines, fields split at
 * commas and at blanks with their bounds, numbers that must fill a field (underflow read,
 * overflow and trailing text refused), and a field as a message shows it. */
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "io/textfile.h"
#include "test_util.h"

static void test_lines(void)
{
    char text[] = "a\nb\r\nc\rd\n\ne";
    char *p = text;
    unsigned line = 0;
    const char *want[] = {"a", "b", "c", "d", "", "e"};
    for (size_t i = 0; i < 6; i++) {
        char *s = atd_tx_next_line(&p, &line);
        ATD_CHECK(s != NULL && strcmp(s, want[i]) == 0);
        ATD_CHECK(line == i + 1);
    }
    ATD_CHECK(atd_tx_next_line(&p, &line) == NULL);
    ATD_CHECK(line == 6);
    char empty[] = "";
    p = empty;
    ATD_CHECK(atd_tx_next_line(&p, &line) == NULL && line == 6);
}

static void test_blank(void)
{
    ATD_CHECK(atd_tx_blank(""));
    ATD_CHECK(atd_tx_blank(" \t "));
    ATD_CHECK(atd_tx_blank("  # time_s, speed_kmh"));
    ATD_CHECK(!atd_tx_blank(" 0, 0"));
    ATD_CHECK(!atd_tx_blank("x # not a comment"));
}

static void test_split(void)
{
    char *f[4];
    char a[] = " t_s , v_kmh ,grade_pct ";
    ATD_CHECK(atd_tx_split(a, 1, f, 4) == 3);
    ATD_CHECK(strcmp(f[0], "t_s") == 0 && strcmp(f[1], "v_kmh") == 0 &&
              strcmp(f[2], "grade_pct") == 0);
    char b[] = "";
    ATD_CHECK(atd_tx_split(b, 1, f, 4) == 1 && f[0][0] == '\0');
    char c[] = "1,";
    ATD_CHECK(atd_tx_split(c, 1, f, 4) == 2 && strcmp(f[0], "1") == 0 && f[1][0] == '\0');
    char d[] = "1,2,3";
    ATD_CHECK(atd_tx_split(d, 1, f, 2) == 3); /* more than max */
    char e[] = "  0 \t 12.5  3 ";
    ATD_CHECK(atd_tx_split(e, 0, f, 4) == 3);
    ATD_CHECK(strcmp(f[0], "0") == 0 && strcmp(f[1], "12.5") == 0 && strcmp(f[2], "3") == 0);
    char g[] = "   ";
    ATD_CHECK(atd_tx_split(g, 0, f, 4) == 0);
    char h[] = "1 2 3";
    ATD_CHECK(atd_tx_split(h, 0, f, 2) == 3);
}

static void test_number(void)
{
    double v = 0.0;
    ATD_CHECK(atd_tx_number("12.5", &v) == 1 && v == 12.5);
    ATD_CHECK(atd_tx_number("-3e2", &v) == 1 && v == -300.0);
    ATD_CHECK(atd_tx_number("", &v) == 0 && isnan(v));
    ATD_CHECK(atd_tx_number("12.5x", &v) == -1 && isnan(v));
    ATD_CHECK(atd_tx_number("x", &v) == -1 && isnan(v));
    ATD_CHECK(atd_tx_number("nan", &v) == -1 && isnan(v));
    ATD_CHECK(atd_tx_number("inf", &v) == -1);
    ATD_CHECK(atd_tx_number("1e400", &v) == -1);
    ATD_CHECK(atd_tx_number("-1e400", &v) == -1);
    /* Underflow reads as the subnormal or zero it rounds to. */
    ATD_CHECK(atd_tx_number("1e-320", &v) == 1 && v > 0.0 && v < DBL_MIN);
    ATD_CHECK(atd_tx_number("1e-400", &v) == 1 && v == 0.0);
}

static void test_shown(void)
{
    char out[64];
    atd_tx_shown("speed_kmh", out, sizeof out);
    ATD_CHECK(strcmp(out, "speed_kmh") == 0);
    atd_tx_shown("a\tb\001", out, sizeof out);
    ATD_CHECK(strcmp(out, "a?b?") == 0);
    char longer[80];
    memset(longer, 'x', 79);
    longer[79] = '\0';
    atd_tx_shown(longer, out, sizeof out);
    ATD_CHECK(strlen(out) == 43 && strcmp(out + 40, "...") == 0);
    char small[8];
    atd_tx_shown("abcdefgh", small, sizeof small);
    ATD_CHECK(strcmp(small, "abcd...") == 0);
}

int main(void)
{
    test_lines();
    test_blank();
    test_split();
    test_number();
    test_shown();
    ATD_TEST_END();
}
