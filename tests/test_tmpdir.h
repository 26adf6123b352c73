/* A test's scratch folder: made under /tmp at the start, removed with its files when every
 * check passed, kept (and named) for a look when one failed. Include after test_util.h. The
 * folder is flat: the tests write files into it, no subfolders. */
#ifndef ATD_TEST_TMPDIR_H
#define ATD_TEST_TMPDIR_H

#include <dirent.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

/* Makes /tmp/atd_<name>_XXXXXX into dir[len]; 0, or -1 with the reason printed. */
static int atd_test_tmpdir_make(char *dir, size_t len, const char *name)
{
    snprintf(dir, len, "/tmp/atd_%s_XXXXXX", name);
    if (mkdtemp(dir) == NULL) {
        perror("mkdtemp");
        return -1;
    }
    return 0;
}

/* Removes the files of dir and dir itself when no check failed; else says where they are. */
static void atd_test_tmpdir_finish(const char *dir)
{
    if (atd_test_failed_ != 0) {
        fprintf(stderr, "test files kept in %s\n", dir);
        return;
    }
    DIR *d = opendir(dir);
    const struct dirent *e;
    while (d != NULL && (e = readdir(d)) != NULL) {
        char p[600];
        if (strcmp(e->d_name, ".") != 0 && strcmp(e->d_name, "..") != 0) {
            snprintf(p, sizeof p, "%s/%s", dir, e->d_name);
            remove(p);
        }
    }
    if (d != NULL) {
        closedir(d);
    }
    rmdir(dir);
}

#endif
