/* libFuzzer harness: the argument parsers of `atdrive run`, `map` and `check`. The first byte
 * picks the command; the rest, split at NUL bytes, are its arguments. The parse-only entry
 * points (tools/cli.h) stop before reading, writing or running anything, so any path or
 * option the fuzzer invents is harmless. Any crash or sanitizer report is a finding. */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

#define MAX_ARGS 32

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size == 0) {
        return 0;
    }
    static const char *const names[] = {"run", "map", "check"};
    int cmd = data[0] % 3;
    /* The arguments, each NUL-terminated: the input's bytes plus one final NUL. */
    char *text = malloc(size);
    if (text == NULL) {
        return 0;
    }
    memcpy(text, data + 1, size - 1);
    text[size - 1] = '\0';
    char name[8];
    strcpy(name, names[cmd]);
    char *argv[MAX_ARGS + 2];
    int argc = 0;
    argv[argc++] = name;
    for (size_t i = 0; i < size - 1 && argc <= MAX_ARGS; i++) {
        argv[argc++] = text + i;
        i += strlen(text + i);
    }
    argv[argc] = NULL;
    int rc = cmd == 0 ? atd_cmd_run_parse_only(argc, argv)
             : cmd == 1 ? atd_cmd_map_parse_only(argc, argv)
                        : atd_cmd_check_parse_only(argc, argv);
    /* Every outcome is one of the documented ones. */
    if (rc != ATD_CLI_ARGS_OK && rc != ATD_EXIT_OK && rc != ATD_EXIT_USAGE) {
        abort();
    }
    free(text);
    return 0;
}
