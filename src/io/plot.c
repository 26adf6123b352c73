/* Line plots through PLplot's cairo drivers. Layout: panels share the page height equally,
 * margins are measured in character heights so that labels fit at any image size, tick
 * labels on the y axis are horizontal and the axis label is moved out by their width, and the
 * legend goes into the corner of the panel that the data leave free (the y range is raised
 * to make room when no corner is free).
 *
 * PLplot calls exit() on a fatal error (plexit); its exit handler cannot prevent that. Every
 * condition that would get there is therefore checked first: the driver must be in PLplot's
 * device list and the output file is created here (mkstemp) before PLplot opens it. */
#define _POSIX_C_SOURCE 200809L

#include <errno.h>
#include <math.h>
#include <plplot.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "atdrive/status.h"
#include "io/plot.h"

#define PLOT_SUFFIX ".partial-XXXXXX"
#define PLOT_DEFAULT_WIDTH 960
#define PLOT_DEFAULT_HEIGHT 640
#define PLOT_DEFAULT_LINE_WIDTH 2.0
/* Longest text handed to PLplot after escaping; longer labels are cut. */
#define PLOT_TEXT_MAX 512
/* Fraction of a range added on each side of the data so curves do not touch the frame. */
#define PLOT_PAD 0.04
/* Character size relative to PLplot's default. */
#define PLOT_TEXT_SCALE 0.9
/* Points tested along each segment when looking for a free legend corner. */
#define PLOT_SEGMENT_SAMPLES 4

/* Colour map 0: background, foreground, the series colours, then grid and marker grey. */
enum {
    COL_BG = 0,
    COL_FG = 1,
    COL_SERIES = 2,
    COL_GRID = COL_SERIES + ATD_PLOT_NCOLORS,
    COL_MARKER,
    COL_COUNT
};
static const PLINT palette_r[COL_COUNT] = {255, 0, 31, 214, 44, 255, 148, 23, 140, 227, 215, 90};
static const PLINT palette_g[COL_COUNT] = {255, 0, 119, 39, 160, 127, 103, 190, 86, 119, 215, 90};
static const PLINT palette_b[COL_COUNT] = {255, 0, 180, 40, 44, 14, 189, 207, 75, 194, 215, 90};

/* Data range of one panel, in world coordinates. */
typedef struct range {
    double x0, x1, y0, y1;
} range;

/* Legend corner: PLplot position flags plus the corner's location in the unit square. */
typedef struct corner {
    PLINT position;
    int right, top;
} corner;

static const corner corners[4] = {
    {PL_POSITION_TOP | PL_POSITION_RIGHT, 1, 1},
    {PL_POSITION_TOP | PL_POSITION_LEFT, 0, 1},
    {PL_POSITION_BOTTOM | PL_POSITION_RIGHT, 1, 0},
    {PL_POSITION_BOTTOM | PL_POSITION_LEFT, 0, 0},
};

/* Copies text for PLplot, whose text escape character '#' must be doubled to appear
 * literally. */
static const char *pl_text(const char *s, char buf[PLOT_TEXT_MAX])
{
    size_t k = 0;
    for (const char *c = s ? s : ""; *c && k + 2 < PLOT_TEXT_MAX; c++) {
        if (*c == '#') {
            buf[k++] = '#';
        }
        buf[k++] = *c;
    }
    buf[k] = '\0';
    return buf;
}

/* Characters of a UTF-8 string (continuation bytes do not count). */
static size_t utf8_len(const char *s)
{
    size_t n = 0;
    for (const unsigned char *c = (const unsigned char *)s; *c; c++) {
        n += (*c & 0xC0) != 0x80;
    }
    return n;
}

static int has_label(const atd_plot_series *s)
{
    return s->label != NULL && s->label[0] != '\0';
}

static const char *panel_name(const atd_plot_panel *p, size_t i, char *buf, size_t len)
{
    if (p->title != NULL && p->title[0] != '\0') {
        snprintf(buf, len, "'%s'", p->title);
    } else {
        snprintf(buf, len, "%zu", i + 1);
    }
    return buf;
}

/* Expands a degenerate or data-tight interval into a drawable one. */
static void pad_interval(double *lo, double *hi, int fixed)
{
    if (fixed) {
        return;
    }
    double span = *hi - *lo;
    if (span <= 0.0) {
        double half = fabs(*lo) > 0.0 ? 0.05 * fabs(*lo) : 0.5;
        *lo -= half;
        *hi += half;
        return;
    }
    *lo -= PLOT_PAD * span;
    *hi += PLOT_PAD * span;
}

/* Range of the finite points of a panel (plus its fixed limits and markers). */
static int panel_range(atd_ctx *ctx, const atd_plot_panel *p, size_t index, range *r)
{
    char name[160];
    double x0 = INFINITY, x1 = -INFINITY, y0 = INFINITY, y1 = -INFINITY;
    size_t finite = 0;
    for (size_t s = 0; s < p->n_series; s++) {
        const atd_plot_series *se = &p->series[s];
        if (se->n > 0 && (se->x == NULL || se->y == NULL)) {
            return atd_ctx_error(ctx, ATD_ERR_INVALID, "plot: panel %s, series %zu has no data "
                                 "arrays", panel_name(p, index, name, sizeof name), s + 1);
        }
        for (size_t k = 0; k < se->n; k++) {
            double x = se->x[k], y = se->y[k];
            if (!isfinite(x) || !isfinite(y)) {
                continue;
            }
            finite++;
            x0 = fmin(x0, x);
            x1 = fmax(x1, x);
            y0 = fmin(y0, y);
            y1 = fmax(y1, y);
        }
    }
    if (finite == 0) {
        return atd_ctx_error(ctx, ATD_ERR_INVALID, "plot: panel %s has no finite data point",
                             panel_name(p, index, name, sizeof name));
    }
    if (p->fixed_x) {
        x0 = p->x_min;
        x1 = p->x_max;
    }
    if (p->fixed_y) {
        y0 = p->y_min;
        y1 = p->y_max;
    }
    if ((p->fixed_x && !(isfinite(x0) && isfinite(x1) && x1 > x0)) ||
        (p->fixed_y && !(isfinite(y0) && isfinite(y1) && y1 > y0))) {
        return atd_ctx_error(ctx, ATD_ERR_INVALID,
                             "plot: panel %s: a fixed axis range must be finite with min < max "
                             "(x %g..%g, y %g..%g)",
                             panel_name(p, index, name, sizeof name), p->x_min, p->x_max,
                             p->y_min, p->y_max);
    }
    pad_interval(&x0, &x1, p->fixed_x);
    pad_interval(&y0, &y1, p->fixed_y);
    *r = (range){x0, x1, y0, y1};
    return ATD_OK;
}

static int validate(atd_ctx *ctx, const atd_plot_figure *fig, const char *path,
                    const char **device)
{
    if (fig == NULL || path == NULL || path[0] == '\0') {
        return atd_ctx_error(ctx, ATD_ERR_INVALID, "plot: needs a figure and an output path");
    }
    const char *dot = strrchr(path, '.');
    const char *slash = strrchr(path, '/');
    if (dot != NULL && (slash == NULL || dot > slash) && strcmp(dot, ".png") == 0) {
        *device = "pngcairo";
    } else if (dot != NULL && (slash == NULL || dot > slash) && strcmp(dot, ".svg") == 0) {
        *device = "svgcairo";
    } else {
        return atd_ctx_error(ctx, ATD_ERR_INVALID,
                             "plot: output '%s' must end in .png or .svg", path);
    }
    if (fig->panels == NULL || fig->n_panels == 0) {
        return atd_ctx_error(ctx, ATD_ERR_INVALID, "plot: figure '%s' has no panels",
                             fig->title ? fig->title : path);
    }
    if ((fig->width_px > 0) != (fig->height_px > 0) || fig->width_px > 20000 ||
        fig->height_px > 20000) {
        return atd_ctx_error(ctx, ATD_ERR_INVALID,
                             "plot: image size %d x %d px: give both (1..20000) or neither",
                             fig->width_px, fig->height_px);
    }
    return ATD_OK;
}

/* PLplot loads its drivers at run time; an absent plplot-driver-cairo would make plinit ask
 * for a device on the terminal, so the device list is checked first. */
static int device_available(const char *device)
{
    int ndev = 128;
    const char **menu = malloc((size_t)ndev * sizeof *menu);
    const char **names = malloc((size_t)ndev * sizeof *names);
    int found = 0;
    if (menu != NULL && names != NULL) {
        plgDevs(&menu, &names, &ndev);
        for (int i = 0; i < ndev && !found; i++) {
            found = names[i] != NULL && strcmp(names[i], device) == 0;
        }
    }
    free(menu);
    free(names);
    return found;
}

/* Legend size as fractions of the viewport, estimated from the character height before the
 * legend is drawn (PLplot reports the size only after drawing). */
typedef struct legend_box {
    double w, h;
} legend_box;

static const double legend_line_len = 0.07;  /* sample line, fraction of viewport width */
static const double legend_text_scale = 0.85;
static const double legend_spacing = 2.0;

static legend_box legend_size(const atd_plot_panel *p, double ch_mm, double vp_w_mm,
                              double vp_h_mm)
{
    size_t lines = 0, longest = 0;
    for (size_t s = 0; s < p->n_series; s++) {
        if (has_label(&p->series[s])) {
            lines++;
            size_t n = utf8_len(p->series[s].label);
            longest = n > longest ? n : longest;
        }
    }
    double ch = ch_mm * legend_text_scale;
    /* 0.62 character heights per character is a generous mean advance for DejaVu Sans. */
    double text_w = (double)longest * 0.62 * ch + 2.5 * ch;
    double w = legend_line_len + text_w / vp_w_mm + 0.03;
    double h = ((double)lines * legend_spacing * ch + 1.2 * ch) / vp_h_mm + 0.02;
    return (legend_box){fmin(w, 1.0), fmin(h, 1.0)};
}

static int in_box(double u, double v, const corner *c, legend_box b)
{
    int in_u = c->right ? u >= 1.0 - b.w : u <= b.w;
    int in_v = c->top ? v >= 1.0 - b.h : v <= b.h;
    return in_u && in_v && u >= 0.0 && u <= 1.0 && v >= 0.0 && v <= 1.0;
}

/* Points of the panel's curves (sampled along each segment) and markers that fall into the
 * legend box at corner c. */
static size_t corner_hits(const atd_plot_panel *p, const range *r, const corner *c,
                          legend_box b)
{
    size_t hits = 0;
    double sx = 1.0 / (r->x1 - r->x0), sy = 1.0 / (r->y1 - r->y0);
    for (size_t s = 0; s < p->n_series; s++) {
        const atd_plot_series *se = &p->series[s];
        for (size_t k = 0; k < se->n; k++) {
            double u = (se->x[k] - r->x0) * sx, v = (se->y[k] - r->y0) * sy;
            if (!isfinite(u) || !isfinite(v)) {
                continue;
            }
            hits += (size_t)in_box(u, v, c, b);
            if (k + 1 >= se->n) {
                continue;
            }
            double u1 = (se->x[k + 1] - r->x0) * sx, v1 = (se->y[k + 1] - r->y0) * sy;
            if (!isfinite(u1) || !isfinite(v1)) {
                continue;
            }
            for (int j = 1; j < PLOT_SEGMENT_SAMPLES; j++) {
                double f = (double)j / PLOT_SEGMENT_SAMPLES;
                hits += (size_t)in_box(u + f * (u1 - u), v + f * (v1 - v), c, b);
            }
        }
    }
    for (size_t m = 0; m < p->n_markers; m++) {
        double u = (p->markers[m].x - r->x0) * sx;
        hits += (size_t)(in_box(u, c->top ? 1.0 : 0.0, c, b) ? 1 : 0);
    }
    return hits;
}

/* Picks the legend corner with the fewest data points under it; when every corner covers
 * data and the y range is automatic, raises the top of the range so that the data stay
 * below the legend. */
static const corner *choose_corner(const atd_plot_panel *p, range *r, legend_box b)
{
    size_t best = 0, best_hits = (size_t)-1;
    for (size_t i = 0; i < 4; i++) {
        size_t h = corner_hits(p, r, &corners[i], b);
        if (h < best_hits) {
            best_hits = h;
            best = i;
        }
    }
    if (best_hits == 0 || p->fixed_y || b.h >= 0.6) {
        return &corners[best];
    }
    r->y1 = r->y0 + (r->y1 - r->y0) / (1.0 - b.h);
    return &corners[0];
}

static PLINT line_style(atd_plot_style s)
{
    switch (s) {
    case ATD_PLOT_DASHED:
        return 3;
    case ATD_PLOT_DOTTED:
        return 2;
    case ATD_PLOT_DASH_DOT:
        return 4;
    case ATD_PLOT_SOLID:
    default:
        return 1;
    }
}

static PLINT series_color(int color)
{
    int c = color % ATD_PLOT_NCOLORS;
    return COL_SERIES + (c < 0 ? c + ATD_PLOT_NCOLORS : c);
}

/* Draws the finite runs of a series as separate lines; an isolated finite point becomes a
 * dot so that it stays visible. */
static void draw_series(const atd_plot_series *se)
{
    plcol0(series_color(se->color));
    pllsty(line_style(se->style));
    plwidth(se->width > 0.0 ? se->width : PLOT_DEFAULT_LINE_WIDTH);
    size_t k = 0;
    while (k < se->n) {
        while (k < se->n && !(isfinite(se->x[k]) && isfinite(se->y[k]))) {
            k++;
        }
        size_t start = k;
        while (k < se->n && isfinite(se->x[k]) && isfinite(se->y[k])) {
            k++;
        }
        size_t len = k - start;
        if (len == 1) {
            plpoin(1, &se->x[start], &se->y[start], 17);
        }
        /* PLplot takes PLINT counts; a longer run is drawn in pieces that share an end. */
        while (len > 1) {
            size_t piece = len > 1000000 ? 1000000 : len;
            plline((PLINT)piece, &se->x[start], &se->y[start]);
            start += piece - 1;
            len -= piece - 1;
        }
    }
    pllsty(1);
}

static void draw_markers(const atd_plot_panel *p, const range *r)
{
    char buf[PLOT_TEXT_MAX];
    for (size_t m = 0; m < p->n_markers; m++) {
        double x = p->markers[m].x;
        if (!isfinite(x) || x < r->x0 || x > r->x1) {
            continue;
        }
        PLFLT xs[2] = {x, x}, ys[2] = {r->y0, r->y1};
        plcol0(COL_MARKER);
        pllsty(2);
        plwidth(1.0);
        plline(2, xs, ys);
        pllsty(1);
        if (p->markers[m].label != NULL && p->markers[m].label[0] != '\0') {
            double dx = 0.008 * (r->x1 - r->x0);
            double y = r->y1 - 0.05 * (r->y1 - r->y0);
            plschr(0.0, 0.75 * PLOT_TEXT_SCALE);
            /* Text runs downwards along the line from just below the top frame. */
            plptex(x + dx, y, 0.0, -1.0, 0.0, pl_text(p->markers[m].label, buf));
            plschr(0.0, PLOT_TEXT_SCALE);
        }
    }
}

static int draw_legend(const atd_plot_panel *p, const corner *c)
{
    size_t n = 0;
    for (size_t s = 0; s < p->n_series; s++) {
        n += (size_t)has_label(&p->series[s]);
    }
    if (n == 0) {
        return ATD_OK;
    }
    PLINT *opts = malloc(n * sizeof *opts), *text_col = malloc(n * sizeof *text_col);
    PLINT *line_col = malloc(n * sizeof *line_col), *line_sty = malloc(n * sizeof *line_sty);
    PLFLT *line_w = malloc(n * sizeof *line_w);
    char **text = calloc(n, sizeof *text);
    int rc = ATD_OK;
    if (!opts || !text_col || !line_col || !line_sty || !line_w || !text) {
        rc = ATD_ERR_NOMEM;
    }
    for (size_t s = 0, k = 0; s < p->n_series && rc == ATD_OK; s++) {
        const atd_plot_series *se = &p->series[s];
        if (!has_label(se)) {
            continue;
        }
        text[k] = malloc(PLOT_TEXT_MAX);
        if (text[k] == NULL) {
            rc = ATD_ERR_NOMEM;
            break;
        }
        pl_text(se->label, text[k]);
        opts[k] = PL_LEGEND_LINE;
        text_col[k] = COL_FG;
        line_col[k] = series_color(se->color);
        line_sty[k] = line_style(se->style);
        line_w[k] = se->width > 0.0 ? se->width : PLOT_DEFAULT_LINE_WIDTH;
        k++;
    }
    if (rc == ATD_OK) {
        PLFLT w, h;
        const char *const *labels = (const char *const *)text;
        pllegend(&w, &h, PL_LEGEND_BACKGROUND | PL_LEGEND_BOUNDING_BOX,
                 c->position | PL_POSITION_INSIDE | PL_POSITION_VIEWPORT, 0.012, 0.02,
                 legend_line_len, COL_BG, COL_GRID, 1, 0, 0, (PLINT)n, opts, 1.0,
                 legend_text_scale, legend_spacing, 0.0, text_col, labels, NULL, NULL, NULL,
                 NULL, line_col, line_sty, line_w, NULL, NULL, NULL, NULL);
    }
    for (size_t k = 0; text != NULL && k < n; k++) {
        free(text[k]);
    }
    free(text);
    free(opts);
    free(text_col);
    free(line_col);
    free(line_sty);
    free(line_w);
    return rc;
}

/* Page geometry in character heights, converted to normalized device coordinates. */
typedef struct layout {
    double ch_x, ch_y;         /* one character height as a fraction of page width, height */
    double ch_mm, page_w_mm, page_h_mm;
} layout;

static int draw_panel(const atd_plot_panel *p, range r, double top, double bottom,
                      const layout *L)
{
    char buf[PLOT_TEXT_MAX];
    double left = 8.0 * L->ch_x, right = 1.0 - 2.0 * L->ch_x;
    double vp_top = top - 2.2 * L->ch_y, vp_bottom = bottom + 4.2 * L->ch_y;
    if (vp_top - vp_bottom < 4.0 * L->ch_y) {
        vp_bottom = vp_top - 4.0 * L->ch_y;
    }
    plvpor(left, right, vp_bottom, vp_top);
    legend_box b = legend_size(p, L->ch_mm, (right - left) * L->page_w_mm,
                               (vp_top - vp_bottom) * L->page_h_mm);
    const corner *c = choose_corner(p, &r, b);
    plwind(r.x0, r.x1, r.y0, r.y1);

    /* Light grid first, then the frame, ticks and numbers over it. */
    plcol0(COL_GRID);
    plwidth(0.8);
    plbox("g", 0.0, 0, "g", 0.0, 0);
    plcol0(COL_FG);
    plwidth(1.0);
    plbox("bcnst", 0.0, 0, "bcnstv", 0.0, 0);
    PLINT digmax, digits;
    plgyax(&digmax, &digits);

    for (size_t s = 0; s < p->n_series; s++) {
        draw_series(&p->series[s]);
    }
    draw_markers(p, &r);
    plcol0(COL_FG);
    plwidth(1.0);
    if (p->title != NULL) {
        plmtex("t", 0.9, 0.5, 0.5, pl_text(p->title, buf));
    }
    if (p->xlabel != NULL) {
        plmtex("b", 2.6, 0.5, 0.5, pl_text(p->xlabel, buf));
    }
    if (p->ylabel != NULL) {
        /* Horizontal tick numbers are about one character height per digit wide. */
        double disp = fmin(1.0 * (double)digits + 1.7, 7.4);
        plmtex("l", disp, 0.5, 0.5, pl_text(p->ylabel, buf));
    }
    return draw_legend(p, c);
}

static int draw_figure(const atd_plot_figure *fig, range *ranges)
{
    char buf[PLOT_TEXT_MAX];
    layout L;
    PLFLT def_mm, ht_mm, xmin, xmax, ymin, ymax;
    /* Slightly smaller than PLplot's default so that long labels fit at 960 px. */
    plschr(0.0, PLOT_TEXT_SCALE);
    plgchr(&def_mm, &ht_mm);
    plgspa(&xmin, &xmax, &ymin, &ymax);
    L.ch_mm = ht_mm;
    L.page_w_mm = xmax - xmin;
    L.page_h_mm = ymax - ymin;
    L.ch_x = ht_mm / L.page_w_mm;
    L.ch_y = ht_mm / L.page_h_mm;

    double top = 1.0;
    if (fig->title != NULL && fig->title[0] != '\0') {
        plvpor(0.0, 1.0, 0.0, 1.0);
        plwind(0.0, 1.0, 0.0, 1.0);
        plcol0(COL_FG);
        plschr(0.0, 1.25 * PLOT_TEXT_SCALE);
        plmtex("t", -1.5, 0.5, 0.5, pl_text(fig->title, buf));
        plschr(0.0, PLOT_TEXT_SCALE);
        top -= 2.6 * L.ch_y;
    }
    double h = top / (double)fig->n_panels;
    for (size_t i = 0; i < fig->n_panels; i++) {
        int rc = draw_panel(&fig->panels[i], ranges[i], top - (double)i * h,
                            top - (double)(i + 1) * h, &L);
        if (rc != ATD_OK) {
            return rc;
        }
    }
    return ATD_OK;
}

int atd_plot_write(atd_ctx *ctx, const atd_plot_figure *fig, const char *path)
{
    const char *device = NULL;
    int rc = validate(ctx, fig, path, &device);
    if (rc != ATD_OK) {
        return rc;
    }
    range *ranges = malloc(fig->n_panels * sizeof *ranges);
    if (ranges == NULL) {
        return atd_ctx_error(ctx, ATD_ERR_NOMEM, "plot: out of memory for '%s'", path);
    }
    for (size_t i = 0; i < fig->n_panels && rc == ATD_OK; i++) {
        rc = panel_range(ctx, &fig->panels[i], i, &ranges[i]);
    }
    if (rc == ATD_OK && !device_available(device)) {
        rc = atd_ctx_error(ctx, ATD_ERR_IO,
                           "plot: PLplot has no '%s' driver (install plplot-driver-cairo) "
                           "to write '%s'", device, path);
    }
    size_t len = strlen(path);
    char *tmp = rc == ATD_OK ? malloc(len + sizeof PLOT_SUFFIX) : NULL;
    if (rc == ATD_OK && tmp == NULL) {
        rc = atd_ctx_error(ctx, ATD_ERR_NOMEM, "plot: out of memory for '%s'", path);
    }
    if (rc == ATD_OK) {
        memcpy(tmp, path, len);
        memcpy(tmp + len, PLOT_SUFFIX, sizeof PLOT_SUFFIX);
        int fd = mkstemp(tmp);
        if (fd < 0) {
            rc = atd_ctx_error(ctx, ATD_ERR_IO, "plot: cannot create '%s' (temporary '%s'): %s",
                               path, tmp, strerror(errno));
        } else {
            /* Images are ordinary results, readable by everyone like the CSV files. */
            (void)fchmod(fd, S_IRUSR | S_IWUSR | S_IRGRP | S_IROTH);
            close(fd);
        }
    }
    if (rc == ATD_OK) {
        PLINT previous, stream;
        plgstrm(&previous);
        plmkstrm(&stream);
        if (stream < 0) {
            rc = atd_ctx_error(ctx, ATD_ERR_IO, "plot: PLplot has no free stream for '%s'",
                               path);
        } else {
            plsdev(device);
            plsfnam(tmp);
            plspage(0.0, 0.0, fig->width_px > 0 ? fig->width_px : PLOT_DEFAULT_WIDTH,
                    fig->height_px > 0 ? fig->height_px : PLOT_DEFAULT_HEIGHT, 0, 0);
            plscmap0(palette_r, palette_g, palette_b, COL_COUNT);
            plinit();
            pladv(0);
            rc = draw_figure(fig, ranges);
            plend1();
            if (rc != ATD_OK) {
                atd_ctx_error(ctx, rc, "plot: out of memory drawing '%s'", path);
            }
        }
        plsstrm(previous);
        struct stat st;
        if (rc == ATD_OK && (stat(tmp, &st) != 0 || st.st_size == 0)) {
            rc = atd_ctx_error(ctx, ATD_ERR_IO, "plot: PLplot wrote nothing to '%s'", path);
        }
        if (rc == ATD_OK && rename(tmp, path) != 0) {
            rc = atd_ctx_error(ctx, ATD_ERR_IO, "plot: cannot rename '%s' to '%s': %s", tmp,
                               path, strerror(errno));
        }
        if (rc != ATD_OK) {
            unlink(tmp);
        }
    }
    free(tmp);
    free(ranges);
    return rc;
}
