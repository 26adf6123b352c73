/* Shared pieces of the fuzz harnesses: a private scratch directory laid out like the
 * repository, so that a fuzzed scenario's relative references ("../params/x.cfg") reach the
 * shipped parameter files, and writing each input there as a file (the loaders take paths). */
#ifndef ATD_FUZZ_UTIL_H
#define ATD_FUZZ_UTIL_H

#include <fcntl.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

/* <scratch>/params -> the source tree's params/, <scratch>/scen/ for the inputs. */
typedef struct fuzz_dir {
    char root[64];
    char input[128]; /* <scratch>/scen/input.cfg */
} fuzz_dir;

/* The directory of the process, for the clean-up at exit. */
static fuzz_dir *fuzz_dir_current;

static void fuzz_dir_remove(void)
{
    char path[128];
    const fuzz_dir *d = fuzz_dir_current;
    unlink(d->input);
    snprintf(path, sizeof path, "%s/scen", d->root);
    rmdir(path);
    snprintf(path, sizeof path, "%s/params", d->root);
    unlink(path);
    rmdir(d->root);
}

/* Creates the scratch directory once per process (removed at exit); exits on failure (a
 * broken harness must not pass silently). Standard input is replaced by /dev/null so that an
 * input naming /dev/stdin reads an empty file instead of waiting for a terminal. */
static void fuzz_dir_init(fuzz_dir *d)
{
    snprintf(d->root, sizeof d->root, "/tmp/atd-fuzz-XXXXXX");
    if (mkdtemp(d->root) == NULL) {
        perror("fuzz: mkdtemp");
        exit(2);
    }
    char path[128];
    snprintf(path, sizeof path, "%s/scen", d->root);
    if (mkdir(path, 0700) != 0) {
        perror("fuzz: mkdir");
        exit(2);
    }
    snprintf(path, sizeof path, "%s/params", d->root);
    if (symlink(ATD_SOURCE_DIR "/params", path) != 0) {
        perror("fuzz: symlink");
        exit(2);
    }
    snprintf(d->input, sizeof d->input, "%s/scen/input.cfg", d->root);
    fuzz_dir_current = d;
    atexit(fuzz_dir_remove);
    int null_fd = open("/dev/null", O_RDONLY);
    if (null_fd < 0 || dup2(null_fd, STDIN_FILENO) < 0) {
        perror("fuzz: /dev/null");
        exit(2);
    }
    close(null_fd);
}

/* Replaces the input file's content by data[size]; exits on failure. */
static void fuzz_write_input(const fuzz_dir *d, const uint8_t *data, size_t size)
{
    int fd = open(d->input, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
    size_t done = 0;
    while (fd >= 0 && done < size) {
        ssize_t w = write(fd, data + done, size - done);
        if (w <= 0) {
            break;
        }
        done += (size_t)w;
    }
    if (fd < 0 || done != size || close(fd) != 0) {
        perror("fuzz: writing the input file");
        exit(2);
    }
}

#endif
